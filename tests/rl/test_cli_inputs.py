"""Bad inputs named before work starts: unwritable outputs, unknown towns among several,
overrides after flags, checkpoints of another policy size, a damaged newest checkpoint, Ctrl-C
during evaluation."""
from __future__ import annotations

import pytest
import torch

from drivesim.evaluation import rollout
from policies.evaluation import resolve_policy
from policies.rl import checkpoint as ckpt
from tests.rl.conftest import pendulum_yaml
from drivesim.cli import dataset, eval as eval_cli, pretrain, render, train


def _one_line_exit_2(capsys, call, *needles):
    with pytest.raises(SystemExit) as stop:
        call()
    assert stop.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    for needle in needles:
        assert needle in err, err


def test_unwritable_output_folders_are_refused_in_one_line(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    out = str(blocker / "sub")
    _one_line_exit_2(capsys, lambda: render.main(["--out", out]), "drivesim-render: error: --out:", "is a file")
    _one_line_exit_2(capsys, lambda: dataset.main(["--out", out]), "--out:")
    _one_line_exit_2(capsys, lambda: eval_cli.main(["--policy", "expert", "--out", out + "/t"]), "drivesim-eval: error: --out:")
    _one_line_exit_2(capsys, lambda: pretrain.main(["--dataset", "drivesim", "--data", str(tmp_path), "--out", out]),
                     "drivesim-pretrain: error: --out:")
    _one_line_exit_2(capsys, lambda: pretrain.main(["--encoder", "vit", "--out", out]), "drivesim-pretrain: error: --out:")
    cfg = pendulum_yaml(tmp_path / "p.yaml", 10)
    _one_line_exit_2(capsys, lambda: train.main([cfg, "--run-dir", out]), "drivesim-train: error: --run-dir:")
    _one_line_exit_2(capsys, lambda: render.main(["--out", "/proc/drivesim"]), "kernel file system")
    assert [p.name for p in tmp_path.iterdir()] == ["file", "p.yaml"]  # nothing written


def test_unknown_town_or_start_among_several_exits_2_before_any_episode(tmp_path, capsys, monkeypatch):
    def no_episode(*a, **k):
        raise AssertionError("an episode ran")

    monkeypatch.setattr(rollout, "_run_cell", no_episode)
    out = str(tmp_path / "t")
    assert eval_cli.main(["--policy", "expert", "--towns", "Town01", "Town99", "--out", out]) == 2
    assert "towns: unknown town 'Town99'" in capsys.readouterr().err
    assert eval_cli.main(["--policy", "expert", "--towns", "Town01", "bad.yaml", "--out", out]) == 2
    assert "towns:" in capsys.readouterr().err
    with pytest.raises(ValueError, match=r"starts: 5"):
        rollout.check_grid(["Town01"], [1, 5])
    assert not list(tmp_path.iterdir())


def test_ctrl_c_during_evaluation_writes_the_finished_episodes(tmp_path, capsys, monkeypatch):
    cells = []

    def one_cell_then_ctrl_c(env_id, town, start, policy, episodes, seed, env_kwargs):
        cells.append((town, start))
        if len(cells) > 1:
            raise KeyboardInterrupt
        return [rollout.EpisodeResult(town, start, seed, 1.0, 5, 0.5, 0.5, 0, 0, 0, False, False)]

    monkeypatch.setattr(rollout, "_run_cell", one_cell_then_ctrl_c)
    out = tmp_path / "t"
    assert eval_cli.main(["--policy", "expert", "--towns", "Town01", "--starts", "1", "2", "--out", str(out),
                          "--no-progress"]) == 130
    assert "interrupted: tables of the finished episodes" in capsys.readouterr().err
    rows = (tmp_path / "t" / "eval.csv").read_text().splitlines()
    assert len(rows) == 2 and "Town01" in rows[1]  # header + the one finished episode


def test_a_policy_that_breaks_midway_makes_eval_exit_1(tmp_path, capsys, monkeypatch):
    def break_second(env_id, town, start, policy, episodes, seed, env_kwargs):
        if start == 2:
            raise RuntimeError("policy exploded")
        return [rollout.EpisodeResult(town, start, seed, 1.0, 5, 0.5, 0.5, 0, 0, 0, False, False)]

    monkeypatch.setattr(rollout, "_run_cell", break_second)
    assert eval_cli.main(["--policy", "expert", "--towns", "Town01", "--starts", "1", "2", "--out",
                          str(tmp_path / "t"), "--no-progress"]) == 1
    err = capsys.readouterr().err
    assert "policy exploded" in err and "incomplete: expert" in err


def test_overrides_may_follow_flags():
    args = train.parse_args(["lanekeep_cpu", "--no-eval", "train.seed=1", "--resume", "experiment.iterations=5"])
    assert args.no_eval and args.resume and args.overrides == ["train.seed=1", "experiment.iterations=5"]


def _pendulum_run(tmp_path, capsys, *over):
    cfg = pendulum_yaml(tmp_path / "p.yaml", 40, random_steps=20, learning_starts=20, log_interval=10,
                        save_interval=20)
    run = tmp_path / "run"
    assert train.main([cfg, "--run-dir", str(run), "--no-progress", *over]) == 0
    capsys.readouterr()
    return cfg, run


def test_resume_with_another_policy_size_is_refused_before_the_env_is_built(tmp_path, capsys, monkeypatch):
    cfg, run = _pendulum_run(tmp_path, capsys)
    newest = ckpt.list_checkpoints(run / "checkpoints")[-1]

    def no_env(*a, **k):
        raise AssertionError("env built")

    monkeypatch.setattr(train, "make_env", no_env)
    assert train.main([cfg, "--run-dir", str(run), "--resume", "train.policy.latent_dim=32",
                       "train.policy.critic_hidden_dims=[32]"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"drivesim-train: error: --resume: {newest}") and len(err.splitlines()) == 1
    assert "train.policy.latent_dim" in err and "train.policy.critic_hidden_dims" in err
    assert "train.policy.actor_hidden_dims" not in err


def test_stale_temp_files_are_removed_at_resume(tmp_path, capsys):
    cfg, run = _pendulum_run(tmp_path, capsys)
    stale = run / "checkpoints" / ".model_00000060.pt.tmp999999999"
    stale.write_bytes(b"half")
    assert train.main([cfg, "--run-dir", str(run), "--resume", "--no-progress"]) == 0  # nothing left to do
    assert not stale.exists()


def test_eval_on_a_run_dir_falls_back_past_a_damaged_newest_checkpoint(tmp_path, capsys):
    _, run = _pendulum_run(tmp_path, capsys)
    older, newest = ckpt.list_checkpoints(run / "checkpoints")[-2:]
    newest.write_bytes(newest.read_bytes()[:100])
    spec = resolve_policy(str(run))
    assert str(older) in spec.source and "1 newer checkpoint(s) unusable" in spec.source
    assert f"skipping {newest}" in capsys.readouterr().err
    with pytest.raises(ckpt.CheckpointError, match=newest.name):  # a file named directly is not replaced
        resolve_policy(str(newest))


def test_eval_refuses_a_checkpoint_whose_weights_do_not_fit_its_config(tmp_path, capsys, monkeypatch):
    _, run = _pendulum_run(tmp_path, capsys)
    newest = ckpt.list_checkpoints(run / "checkpoints")[-1]
    payload = ckpt.load(newest)
    payload["config"]["policy"]["actor_hidden_dims"] = [32]  # the weights are [64, 64]
    torch.save(payload, newest)

    def no_episode(*a, **k):
        raise AssertionError("an episode ran")

    monkeypatch.setattr(rollout, "_run_cell", no_episode)
    assert eval_cli.main(["--policy", str(newest), "--towns", "Town01", "--out", str(tmp_path / "t")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"drivesim-eval: error: {newest}: weights do not fit") and len(err.splitlines()) == 1
    assert "actor.net.0.weight" in err


def test_bench_user_errors_are_one_line_and_exit_2(capsys):
    from drivesim.cli import bench

    for argv, needle in ((["sac", "nosuchconfig"], "drivesim-bench sac: error: config: 'nosuchconfig'"),
                         (["render", "--town", "Town99"], "drivesim-bench render: error: unknown town 'Town99'"),
                         (["env", "--env-id", "Bogus-v0", "--steps", "5"], "drivesim-bench env:")):
        assert bench.main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith(needle) and len(err.splitlines()) == 1 and "Traceback" not in err, err


def test_resume_means_it_a_folder_without_a_usable_checkpoint_is_refused_naming_the_files(tmp_path, capsys,
                                                                                         monkeypatch):
    cfg = pendulum_yaml(tmp_path / "p.yaml", 20, random_steps=10, learning_starts=10, log_interval=10,
                        save_interval=10)

    def no_env(*a, **k):
        raise AssertionError("env built")

    monkeypatch.setattr(train, "make_env", no_env)
    missing = tmp_path / "nothing_here"
    assert train.main([cfg, "--run-dir", str(missing), "--resume", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"{missing / 'checkpoints'}: no checkpoint" in err
    assert "--resume-or-start" in err and not (missing / "config.yaml").exists()
    broken = tmp_path / "broken"
    (broken / "checkpoints").mkdir(parents=True)
    for name in ("model_00000010.pt", "model_00000020.pt"):
        (broken / "checkpoints" / name).write_bytes(b"not a checkpoint")
    with pytest.warns(RuntimeWarning) as warned:
        assert train.main([cfg, "--run-dir", str(broken), "--resume", "--no-progress"]) == 2
    assert len(warned) == 2  # each file read once
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "no usable checkpoint (refused: " in err
    assert "model_00000010.pt" in err and "model_00000020.pt" in err and not (broken / "config.yaml").exists()
    monkeypatch.undo()
    fresh = tmp_path / "fresh"
    assert train.main([cfg, "--run-dir", str(fresh), "--resume-or-start", "--no-progress", "--no-eval"]) == 0
    assert "no usable checkpoint to resume from: starting fresh" in capsys.readouterr().out
    assert ckpt.list_checkpoints(fresh / "checkpoints")


def _returns_2_in_one_line(capsys, code: int, *needles: str) -> None:
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "Traceback" not in err, err
    for needle in needles:
        assert needle in err, err


def test_bad_towns_ids_driver_files_and_yaml_tags_are_one_line_before_any_work(tmp_path, capsys, monkeypatch):
    """What used to surface as a traceback (a worker's, after scenes were built) or as an
    'incomplete' evaluation: each is refused in the parent, naming the culprit."""
    monkeypatch.setattr("drivesim.dataset.collect", lambda *a, **k: pytest.fail("collection started"))
    monkeypatch.setattr(rollout, "_run_cell", lambda *a, **k: pytest.fail("an episode ran"))
    out = tmp_path / "out"
    _returns_2_in_one_line(capsys, dataset.main(["towns=[Town01,Town99]", "--out", str(out)]),
                           "towns[1]: unknown town 'Town99'")
    crafted = tmp_path / "crafted.pt"

    class Runs:
        def __reduce__(self):
            return (print, ("ran",))

    torch.save({"policy": Runs()}, crafted)
    _returns_2_in_one_line(capsys, dataset.main([f"driver.policy={crafted}", "--out", str(out)]),
                           str(crafted), "refused")
    _returns_2_in_one_line(capsys, eval_cli.main(["--env-id", "DriveSim-Bogus-v0", "--policy", "random", "--out",
                                                  str(out / "t")]), "--env-id: 'DriveSim-Bogus-v0'")
    tagged = tmp_path / "tagged.yaml"
    tagged.write_text('experiment: !!python/object/apply:print ["ran"]\n')
    _returns_2_in_one_line(capsys, train.main([str(tagged)]), str(tagged), "not a plain YAML config")
    assert not out.exists()
