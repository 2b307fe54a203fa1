"""Shared helpers for the SAC / runner tests: tiny state-only configs on Pendulum-v1."""
from __future__ import annotations

import copy
from typing import Any

import pytest
import torch

REPO = __import__("pathlib").Path(__file__).resolve().parents[2]
PYTHON = str(REPO / ".venv" / "bin" / "python") if (REPO / ".venv" / "bin" / "python").exists() else "python"

#: SAC on Pendulum-v1 from the state vector; small nets so one update costs ~3 ms on a core
PENDULUM_TRAIN_CFG: dict[str, Any] = {
    "seed": 0, "random_steps": 1000, "learning_starts": 1000, "log_interval": 200, "save_interval": 10**6,
    "algorithm": {"actor_lr": 1e-3, "critic_lr": 1e-3, "alpha_lr": 1e-3, "batch_size": 128,
                  "init_temperature": 1.0, "tau": 0.01},
    "policy": {"fusion": None, "actor_hidden_dims": [64, 64], "critic_hidden_dims": [64, 64]},
    "replay": {"capacity": 20000},
}


def pendulum_cfg(**over: Any) -> dict[str, Any]:
    cfg = copy.deepcopy(PENDULUM_TRAIN_CFG)
    for k, v in over.items():
        if isinstance(v, dict):
            cfg.setdefault(k, {}).update(v)
        else:
            cfg[k] = v
    return cfg


def pendulum_runner(run_dir: Any, **over: Any) -> Any:
    """An OffPolicyRunner on Pendulum-v1 that saves every 40 steps and keeps 2 checkpoints."""
    from policies.rl import GymnasiumVecEnv, OffPolicyRunner

    env = GymnasiumVecEnv("Pendulum-v1", num_envs=1, seed=0)
    base = dict(random_steps=50, learning_starts=50, log_interval=20, save_interval=40, keep_checkpoints=2,
                algorithm={"batch_size": 16})
    return OffPolicyRunner(env, pendulum_cfg(**{**base, **over}), run_dir, "cpu")


def record_steps(env: Any) -> tuple[list, list]:
    """Wrap ``env.step`` to record each step's next states and the true final states of the
    episodes that ended: ``(states, finals)``, filled as the env steps."""
    states: list = []
    finals: list = []
    step = env.step

    def spy(actions: Any) -> Any:
        out = step(actions)
        states.append(out[0]["state"].clone())
        if "final_observation" in out[3]:
            finals.append(out[3]["final_observation"]["state"].clone())
        return out

    env.step = spy
    return states, finals


@pytest.fixture(autouse=True)
def _one_thread():
    torch.set_num_threads(1)
    yield


def pendulum_yaml(path, iterations: int, **train_over: Any) -> str:
    """A drivesim-train config file for Pendulum-v1 (no evaluation)."""
    import yaml

    cfg = {"experiment": {"name": "pendulum", "iterations": iterations, "device": "cpu"},
           "env": {"id": "Pendulum-v1", "num_envs": 1}, "train": pendulum_cfg(**train_over),
           "eval": {"enabled": False}}
    path.write_text(yaml.safe_dump(cfg))
    return str(path)
