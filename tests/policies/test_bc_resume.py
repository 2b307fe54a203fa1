"""Resumable BC: a run killed between resume points, and one stopped by SIGTERM, each resumed
from ``resume.pt`` in a fresh random state, end bit-identical to an uninterrupted run on one
thread; a resume point of another config is refused naming the key; a failed write (ENOSPC)
leaves the previous resume point whole."""
import errno
import os
import signal

import numpy as np
import pytest
import torch

from drivesim.dataset import write_episode
from policies.pretrain import bc_resume
from policies.pretrain.driving import DrivingDataset, select_episodes
from policies.pretrain.driving_model import AUX_LABELS
from policies.pretrain.driving_train import BCConfig, BCStopped, train_bc
from policies.rl.config import PolicyConfig
from scenes.configtools import to_plain
from tests.policies.helpers import TINY_BC_POLICY as POLICY



@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    root = tmp_path_factory.mktemp("bc_resume_data")
    rng = np.random.default_rng(0)
    for i in range(2):
        n = 40
        obs = {"rgb": rng.integers(0, 255, (n, 32, 32, 3), dtype=np.uint8),
               "depth": rng.uniform(1, 20, (n, 32, 32)).astype(np.float16),
               "lidar": rng.normal(0, 5, (n, 64, 3)).astype(np.float16), "state": rng.normal(0, 1, (n, 8)).astype(np.float32)}
        action = rng.uniform(-1, 1, (n, 2)).astype(np.float32)
        labels = {k: rng.normal(0, 1, n).astype(np.float32) for k in AUX_LABELS}
        labels.update(speed=np.zeros(n, np.float32), command=np.zeros(n, np.int64))
        arrays = {"action": action, "applied_action": action, "noisy": np.zeros(n, bool), "reward": np.zeros(n, np.float32)}
        meta = {"task": "DriveSim-LaneKeep-v0", "town": "Town01", "start": 1, "seed": i, "steps": n, "state_layout": []}
        (root / "episodes").mkdir(exist_ok=True)
        write_episode(root / "episodes" / f"ep{i}.h5", obs, arrays, labels, meta)
    return DrivingDataset(select_episodes(root), random_shift_pad=2)


def _cfg(**kw) -> BCConfig:
    return BCConfig(**{"epochs": 3, "batch_size": 16, "lr": 1e-3, "save_interval": 2, "seed": 3,
                       "policy": PolicyConfig(**POLICY), **kw})


def _made_with(cfg: BCConfig) -> dict:
    return bc_resume.fingerprint(to_plain(cfg), ["ep0", "ep1"])


def _weights(out) -> dict:
    from policies.rl.bc_file import read_bc_file

    return read_bc_file(out / "bc.pt")["state_dict"]


def _interrupted(monkeypatch, at_update: int, how):
    """Make the ``at_update``-th gradient step raise (a kill) or send SIGTERM to this process."""
    real, calls = torch.nn.utils.clip_grad_norm_, [0]

    def step(*a, **k):
        calls[0] += 1
        if calls[0] == at_update:
            how()
        return real(*a, **k)

    monkeypatch.setattr(torch.nn.utils, "clip_grad_norm_", step)


class Killed(Exception):
    pass


def _kill():
    raise Killed


def test_a_killed_and_a_sigtermed_bc_run_resume_to_the_uninterrupted_end(dataset, tmp_path, monkeypatch):
    torch.set_num_threads(1)
    cfg = _cfg()
    whole = tmp_path / "whole"
    last = train_bc(dataset, {}, cfg, whole, made_with=_made_with(cfg), log=lambda _: None)
    assert last["updates"] == 15  # 80 frames, batches of 16: 5 per epoch, 3 epochs
    reference = _weights(whole)
    for name, at, how in (("killed", 8, _kill), ("sigterm", 12, lambda: os.kill(os.getpid(), signal.SIGTERM))):
        out = tmp_path / name
        with monkeypatch.context() as m:
            _interrupted(m, at, how)
            with pytest.raises(Killed if name == "killed" else BCStopped):
                train_bc(dataset, {}, cfg, out, made_with=_made_with(cfg), log=lambda _: None)
        saved = bc_resume.read(out, _made_with(cfg), required=True)
        # the kill came during update 8: the last resume point is update 6; SIGTERM saves at once
        assert saved["progress"]["updates"] == (6 if name == "killed" else 12)
        assert 0 < saved["progress"]["position"] < 80 and not (out / "bc.pt").exists()  # mid-epoch
        torch.manual_seed(12345)  # a fresh process's random state: the resume point must restore its own
        np.random.seed(54321)
        resumed = train_bc(dataset, {}, cfg, out, made_with=_made_with(cfg), resume_from=saved, log=lambda _: None)
        assert resumed["updates"] == 15 and resumed["train_action_loss"] == last["train_action_loss"]
        got = _weights(out)
        assert set(got) == set(reference)
        assert all(torch.equal(got[k], reference[k]) for k in reference), name


def test_a_resume_point_of_another_config_is_refused_naming_the_key(dataset, tmp_path):
    cfg = _cfg(epochs=1)
    train_bc(dataset, {}, cfg, tmp_path, made_with=_made_with(cfg), log=lambda _: None)
    with pytest.raises(bc_resume.BCResumeError, match=r"config\.lr \(0\.001 != 0\.01\)"):
        bc_resume.read(tmp_path, _made_with(_cfg(epochs=1, lr=1e-2)), required=True)
    with pytest.raises(bc_resume.BCResumeError, match="no resume point.*--resume-or-start"):
        bc_resume.read(tmp_path / "empty", _made_with(cfg), required=True)
    assert bc_resume.read(tmp_path / "empty", _made_with(cfg), required=False) is None


def test_a_resume_point_write_that_runs_out_of_space_leaves_the_previous_one(dataset, tmp_path, monkeypatch):
    cfg = _cfg(epochs=1)
    train_bc(dataset, {}, cfg, tmp_path, made_with=_made_with(cfg), log=lambda _: None)
    before = bc_resume.path(tmp_path).read_bytes()

    def full(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(torch, "save", full)
    with pytest.raises(OSError, match="No space left"):
        train_bc(dataset, {}, cfg, tmp_path, made_with=_made_with(cfg), log=lambda _: None)
    assert bc_resume.path(tmp_path).read_bytes() == before
    assert not [p for p in tmp_path.iterdir() if ".tmp" in p.name]  # no half-written file left
