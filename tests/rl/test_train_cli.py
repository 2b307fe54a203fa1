"""drivesim-train: config validation, run directory, resume, and SIGKILL at random moments."""
from __future__ import annotations

import os
import signal
import subprocess
import time

import pytest
import torch
import yaml

from policies.rl import checkpoint as ckpt
from policies.rl.run_log import read_csv
from tests.rl.conftest import PYTHON, REPO, pendulum_yaml
from drivesim.cli import train
from drivesim.cli.soak_train import kill_and_resume


def test_unknown_override_key_is_rejected_naming_it(tmp_path, capsys):
    cfg = pendulum_yaml(tmp_path / "p.yaml", 10)
    assert train.main([cfg, "train.algorithm.batchsize=64", "--run-dir", str(tmp_path / "r")]) == 2
    assert "train.algorithm.batchsize: unknown key" in capsys.readouterr().err
    assert train.main([cfg, "train.algorithm.gamma=high", "--run-dir", str(tmp_path / "r")]) == 2
    assert "train.algorithm.gamma: expected a number" in capsys.readouterr().err
    assert train.main([cfg, "train.algorithm.gamma=1.5", "--run-dir", str(tmp_path / "r")]) == 2
    assert "train.algorithm.gamma: must be in [0, 1]" in capsys.readouterr().err
    assert train.main([cfg, "train.algorithm.batch_size=-4", "--run-dir", str(tmp_path / "r")]) == 2
    assert "train.algorithm.batch_size: must be >= 1, got -4" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()  # refused before the run directory (or any env) exists
    assert train.main([cfg, "experiment.iterations=0", "--run-dir", str(tmp_path / "r")]) == 2
    assert "experiment.iterations" in capsys.readouterr().err
    with pytest.raises(ValueError, match="neither a file nor a shipped config"):
        train.resolve_config_path("no_such_config")


def test_print_config_shows_the_resolved_config_and_builds_nothing(tmp_path, capsys):
    cfg = pendulum_yaml(tmp_path / "p.yaml", 10)
    assert train.main([cfg, "train.algorithm.batch_size=64", "--print-config", "--run-dir", str(tmp_path / "r")]) == 0
    shown = yaml.safe_load(capsys.readouterr().out)
    assert shown["train"]["algorithm"]["batch_size"] == 64 and shown["experiment"]["iterations"] == 10
    assert shown["train"]["algorithm"]["gamma"] == 0.99  # a default filled in
    assert not (tmp_path / "r").exists()


def test_shipped_configs_validate():
    for name in ("lanekeep_cpu", "follow_cpu", "lanekeep_paper"):
        cfg = train.build_config(train.resolve_config_path(name), [])
        assert cfg.env.id.startswith("DriveSim-")
        assert cfg.train.algorithm.batch_size == 32 and cfg.train.algorithm.critic_lr == 1e-4
    cpu = train.build_config(train.resolve_config_path("lanekeep_cpu"), ["env.kwargs.town=Town02"])
    assert cpu.env.kwargs["town"] == "Town02" and cpu.train.policy.fusion == "cpu"


def test_command_configs_need_their_bc_file_and_hold_no_waypoints(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the configs name runs/bc_*/bc.pt relative to where one runs them
    # the scratch recipe of the configs' header comment
    scratch = ["train.policy.pretrained=null", "train.policy.pretrained_actor=false", "train.policy.freeze_encoder=false",
               "train.policy.residual_scale=0", "train.policy.log_std_max=2", "train.algorithm.bc_weight=0",
               "train.prior_data.paths=[]",
               "train.prior_data.critic_updates=0"]
    for name, bc in (("lanekeep_cmd_cpu", "runs/bc_town01/bc.pt"), ("follow_cmd_cpu", "runs/bc_follow/bc.pt")):
        cfg = train.build_config(train.resolve_config_path(name), scratch)
        assert cfg.env.kwargs["sensors"]["state"] == {"route": "command"}
        assert cfg.experiment.max_minutes == 0  # budgeted in steps, not minutes
        assert cfg.train.algorithm.bc_weight == 0 and not cfg.train.prior_data.paths
        with pytest.raises(ValueError, match=f"train.policy.pretrained: no such file: '{bc}'"):
            train.build_config(train.resolve_config_path(name), ["experiment.name=x"])
    with pytest.raises(ValueError, match="train.algorithm.bc_weight: needs policy.pretrained_actor"):
        train.build_config(train.resolve_config_path("lanekeep_cmd_cpu"), [x for x in scratch if "bc_weight" not in x])


def test_pendulum_run_directory_and_resume(tmp_path, capsys):
    cfg = pendulum_yaml(tmp_path / "p.yaml", 60, random_steps=20, learning_starts=20, log_interval=10,
                        save_interval=20)
    run = tmp_path / "run"
    assert train.main([cfg, "--run-dir", str(run), "--no-progress"]) == 0
    out = capsys.readouterr().out
    for name in ("checkpoints", "tb", "metrics.csv", "learning_curve.png", "config.yaml"):
        assert (run / name).exists(), name
        assert name.split(".")[0] in out or name == "config.yaml"
    assert [int(r["iteration"]) for r in read_csv(run / "metrics.csv")] == [10, 20, 30, 40, 50, 60]
    assert train.main([cfg, "experiment.iterations=80", "--run-dir", str(run), "--resume", "--no-progress"]) == 0
    assert "resumed from" in capsys.readouterr().out
    assert [int(r["iteration"]) for r in read_csv(run / "metrics.csv")][-2:] == [70, 80]
    assert ckpt.load(ckpt.list_checkpoints(run / "checkpoints")[-1])["iteration"] == 80


def _spawn(args, log):
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(REPO)}
    return subprocess.Popen([PYTHON, "-m", "drivesim.cli.train", *args], cwd=REPO, env=env, stdout=log,
                            stderr=subprocess.STDOUT)


@pytest.mark.slow
def test_sigkill_at_random_moments_then_resume(tmp_path):
    """drivesim.cli.soak_train: saves every 5 iterations (~20 ms of training), so many kills land
    inside a save; every resume loses at most one save interval."""
    report = kill_and_resume(tmp_path, kills=4, seed=1234, iterations=800, save_interval=5)
    assert report["survived"] == report["kills"] == 4 and report["max_lost"] <= 5
    assert report["resumes"] == 4 and report["final_exit_code"] == 0
    resumed_at = [r["checkpoint"] for r in report["rounds"]]
    assert resumed_at == sorted(resumed_at) and resumed_at[-1] > resumed_at[0]
    text = (tmp_path / "log.txt").read_text()
    for it in resumed_at:
        assert f"(iteration {it}," in text
    run = tmp_path / "run"
    final = ckpt.load(ckpt.list_checkpoints(run / "checkpoints")[-1])
    assert final["iteration"] == 800 and final["total_env_steps"] == 800
    assert report["rows_unique"] and report["final_iteration"] == 800  # rows after a lost checkpoint dropped
    assert report["temp_files_left"] == 0  # temp files of killed saves cleaned up


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_stop_signal_saves_and_exits_cleanly(tmp_path, sig):
    """SIGTERM (a scheduler's notice) or SIGINT (Ctrl-C) mid-run: the iteration finishes, a
    checkpoint of exactly the last logged iteration is saved, the exit code is 128 + the signal,
    and --resume continues from there to the end."""
    cfg = pendulum_yaml(tmp_path / "p.yaml", 100000, random_steps=20, learning_starts=20, log_interval=5,
                        save_interval=100000)
    run = tmp_path / "run"
    base = [cfg, "--run-dir", str(run), "--no-progress", "--no-eval"]
    with open(tmp_path / "log.txt", "wb") as log:
        proc = _spawn(base, log)
        try:
            t0 = time.time()
            while time.time() - t0 < 120 and proc.poll() is None:
                if (run / "metrics.csv").exists() and len(read_csv(run / "metrics.csv")) >= 3:
                    break
                time.sleep(0.05)
            proc.send_signal(sig)
            assert proc.wait(timeout=120) == 128 + sig
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    assert f"stopped by {signal.Signals(sig).name}" in (tmp_path / "log.txt").read_text()
    saved = ckpt.load(ckpt.list_checkpoints(run / "checkpoints")[-1])
    assert saved["iteration"] == int(read_csv(run / "metrics.csv")[-1]["iteration"]) < 100000
    stop_at = saved["iteration"]
    assert train.main([cfg, f"experiment.iterations={stop_at + 10}", "--run-dir", str(run), "--resume",
                       "--no-progress", "--no-eval"]) == 0
    assert ckpt.load(ckpt.list_checkpoints(run / "checkpoints")[-1])["iteration"] == stop_at + 10
