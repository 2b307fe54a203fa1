"""Checkpoints: atomic writes, refusal of truncated / mismatched files, fallback, resume continuity."""
from __future__ import annotations

import os

import pytest
import torch

from policies.rl import GymnasiumVecEnv, OffPolicyRunner
from policies.rl import checkpoint as ckpt
from tests.rl.conftest import pendulum_cfg, pendulum_runner


_runner = pendulum_runner


def test_atomic_write_leaves_old_file_when_the_writer_dies(tmp_path, monkeypatch):
    path = tmp_path / "model_00000001.pt"
    ckpt.save_atomic({"a": 1}, path)

    def dying_save(obj, f, *a, **k):
        f.write(b"half a checkpoint")
        raise KeyboardInterrupt  # like a kill in the middle of torch.save

    monkeypatch.setattr(torch, "save", dying_save)
    with pytest.raises(KeyboardInterrupt):
        ckpt.save_atomic({"a": 2}, path)
    monkeypatch.undo()
    assert torch.load(path) == {"a": 1}
    assert [p.name for p in tmp_path.iterdir()] == [path.name]  # temp file removed


def test_saves_are_pruned_and_stale_temp_files_ignored(tmp_path):
    r = _runner(tmp_path)
    r.learn(200)
    names = sorted(p.name for p in ckpt.list_checkpoints(tmp_path / "checkpoints"))
    assert names == ["model_00000160.pt", "model_00000200.pt"]  # keep_checkpoints = 2
    (tmp_path / "checkpoints" / ".model_00000240.pt.tmp999999999").write_bytes(b"junk")  # a crash left it
    assert len(ckpt.list_checkpoints(tmp_path / "checkpoints")) == 2
    ckpt.prune(tmp_path / "checkpoints", 2)
    assert not list((tmp_path / "checkpoints").glob(".model_*"))


def test_truncated_and_mismatched_checkpoints_are_refused_and_resume_falls_back(tmp_path):
    r = _runner(tmp_path)
    r.learn(120)
    d = tmp_path / "checkpoints"
    older, newest = ckpt.list_checkpoints(d)
    data = newest.read_bytes()
    newest.write_bytes(data[: len(data) // 2])  # truncated, e.g. a disk that filled up
    with pytest.raises(ckpt.CheckpointError, match=newest.name):
        r.load(newest)
    spec = {"state": ((4,), torch.float32)}
    with pytest.raises(ckpt.CheckpointError, match=rf"{older.name}.*observations"):
        ckpt.load(older, spec, 1)
    with pytest.raises(ckpt.CheckpointError, match=rf"{older.name}.*made for 1 actions.*has 2"):
        ckpt.load(older, None, 2)
    fresh = _runner(tmp_path)
    with pytest.warns(RuntimeWarning, match=newest.name):
        used = fresh.resume()
    assert used == older and fresh.iteration == 80


def test_checkpoint_from_other_spaces_is_refused_on_resume(tmp_path):
    r = _runner(tmp_path)
    r.learn(40)
    env = GymnasiumVecEnv("MountainCarContinuous-v0", num_envs=1)
    other = OffPolicyRunner(env, pendulum_cfg(), tmp_path, "cpu")
    with pytest.warns(RuntimeWarning, match="made for observations"):
        assert other.resume() is None


def test_resume_restores_lr_temperature_counters_weights_and_rng(tmp_path):
    r = _runner(tmp_path, algorithm={"batch_size": 16, "actor_lr": 3e-4})
    r.learn(120)
    saved = ckpt.load(ckpt.list_checkpoints(tmp_path / "checkpoints")[-1])
    fresh = _runner(tmp_path, algorithm={"batch_size": 16, "actor_lr": 3e-4})
    fresh.resume()
    a, b = r.alg, fresh.alg
    assert fresh.iteration == r.iteration == 120
    assert fresh.total_env_steps == r.total_env_steps == saved["total_env_steps"]
    assert b.num_updates == a.num_updates == saved["algorithm"]["num_updates"] > 0
    assert b.log_alpha.item() == a.log_alpha.item() != torch.log(torch.tensor(1.0)).item()
    assert b.actor_optimizer.param_groups[0]["lr"] == 3e-4 and b.critic_optimizer.param_groups[0]["lr"] == 1e-3
    assert b.actor_optimizer.state_dict()["state"][0]["step"] == a.actor_optimizer.state_dict()["state"][0]["step"]
    for (n, p), q in zip(a.policy.state_dict().items(), b.policy.state_dict().values()):
        assert torch.equal(p, q), n
    assert torch.equal(torch.get_rng_state(), saved["rng"]["torch"])
    # and training goes on from there (without save_replay the replay starts empty: updates resume
    # once learning_starts new transitions are in)
    fresh.learn(80)
    assert fresh.iteration == 200 and b.num_updates == a.num_updates + 31
    assert os.path.exists(tmp_path / "metrics.csv")


def test_resume_with_save_replay_restores_the_buffer_and_updates_at_once(tmp_path):
    r = _runner(tmp_path, save_replay=True)
    r.learn(120)
    fresh = _runner(tmp_path, save_replay=True)
    fresh.resume()
    assert len(fresh.replay) == len(r.replay) == 120
    assert sorted(fresh.replay.rewards[:120].flatten().tolist()) == sorted(r.replay.rewards[:120].flatten().tolist())
    before = fresh.alg.num_updates
    fresh.learn(10)  # no wait for learning_starts: one update per step from the first one
    assert fresh.alg.num_updates == before + 10


def test_replay_of_another_iteration_is_not_used(tmp_path):
    r = _runner(tmp_path, save_replay=True)
    r.learn(120)
    path = tmp_path / "checkpoints" / "replay.pt"
    saved = torch.load(path, weights_only=True)  # plain data: loads without trusting the file
    saved["iteration"] = 80  # as if the run died between the checkpoint and its replay
    torch.save(saved, path)
    fresh = _runner(tmp_path, save_replay=True)
    with pytest.warns(RuntimeWarning, match="empty replay"):
        fresh.resume()
    assert fresh.iteration == 120 and len(fresh.replay) == 0
    path.write_bytes(b"not a torch file")
    with pytest.warns(RuntimeWarning, match="replay not restored"):
        _runner(tmp_path, save_replay=True).resume()
