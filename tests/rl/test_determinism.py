"""Training on the CPU repeats exactly: the same config and seed give bit-identical parameters,
optimiser states and temperature after 200 updates, in two separate processes."""
from __future__ import annotations

import os
import subprocess

import pytest
import torch
import yaml

from policies.rl import checkpoint as ckpt
from tests.rl.conftest import PYTHON, REPO, pendulum_yaml
from tests.rl.helpers import TINY_FUSION, TINY_SENSORS


def _train_twice(tmp_path, cfg_path: str) -> tuple[dict, dict]:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(REPO)}
    procs = [subprocess.Popen([PYTHON, "-m", "drivesim.cli.train", cfg_path, "--run-dir", str(tmp_path / f"run{i}"),
                               "--no-progress"], cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
             for i in range(2)]
    for p in procs:
        out = p.communicate(timeout=900)[0].decode()
        assert p.returncode == 0, out[-2000:]
    return tuple(ckpt.load(ckpt.list_checkpoints(tmp_path / f"run{i}" / "checkpoints")[-1]) for i in range(2))


def _assert_identical(a: dict, b: dict, updates: int) -> None:
    assert a["algorithm"]["num_updates"] == b["algorithm"]["num_updates"] == updates
    for name, value in a["algorithm"]["policy"].items():
        assert torch.equal(value, b["algorithm"]["policy"][name]), name
    assert torch.equal(a["algorithm"]["log_alpha"], b["algorithm"]["log_alpha"])
    for opt in ("critic_optimizer", "actor_optimizer"):
        for k, state in a["algorithm"][opt]["state"].items():
            for field, value in state.items():
                assert torch.equal(value, b["algorithm"][opt]["state"][k][field]), (opt, k, field)


def test_pendulum_training_repeats_bit_for_bit(tmp_path):
    cfg = pendulum_yaml(tmp_path / "p.yaml", 219, random_steps=20, learning_starts=20, log_interval=73,
                        save_interval=219)
    _assert_identical(*_train_twice(tmp_path, cfg), updates=200)


@pytest.mark.slow
def test_fusion_training_on_lanekeep_repeats_bit_for_bit(tmp_path):
    cfg = {"experiment": {"name": "det", "iterations": 207, "device": "cpu"},
           "env": {"id": "DriveSim-LaneKeep-v0", "num_envs": 1,
                   "kwargs": {"town": "Town01", "start": "random", "max_episode_steps": 60, "sensors": TINY_SENSORS}},
           "train": {"seed": 3, "random_steps": 8, "learning_starts": 8, "log_interval": 69, "save_interval": 207,
                     "algorithm": {"batch_size": 4, "random_shift_pad": 2},
                     "policy": {"fusion": "cpu", "fusion_overrides": TINY_FUSION, "latent_dim": 16,
                                "actor_hidden_dims": [32], "critic_hidden_dims": [32]},
                     "replay": {"capacity": 300, "memory_budget_gb": 0.1}},
           "eval": {"enabled": False}}
    path = tmp_path / "det.yaml"
    path.write_text(yaml.safe_dump(cfg))
    _assert_identical(*_train_twice(tmp_path, str(path)), updates=200)
