"""torchrun --nproc_per_node 2 with gloo: ranks see different data yet hold identical parameters."""
from __future__ import annotations

import os
import subprocess

import pytest
import torch

from tests.rl.conftest import PYTHON, REPO


@pytest.mark.slow
def test_two_gloo_ranks_stay_identical(tmp_path):
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(REPO)}
    cmd = [PYTHON, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node", "2",
           "-m", "tests.rl.dist_worker", str(tmp_path)]
    proc = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    r0, r1 = (torch.load(tmp_path / f"rank{r}.pt", weights_only=False) for r in (0, 1))
    assert r0["world_size"] == r1["world_size"] == 2
    assert r0["num_updates"] == r1["num_updates"] == 49  # iterations 32..80
    assert r0["max_spread"] == r1["max_spread"] == 0.0  # checked after every update inside the run
    for k, v in r0["params"].items():
        assert torch.equal(v, r1["params"][k]), k
    assert torch.equal(r0["log_alpha"], r1["log_alpha"])
    # the ranks collected different experience (seed + rank), so agreement comes from averaging
    assert not torch.allclose(r0["states"], r1["states"])
    assert r0["env_steps"] == 160  # counted over both ranks
    # rank 0 alone writes the run's outputs
    assert (tmp_path / "run" / "checkpoints").is_dir() and (tmp_path / "run" / "metrics.csv").exists()


@pytest.mark.slow
def test_drivesim_train_under_torchrun(tmp_path):
    from tests.rl.conftest import pendulum_yaml

    cfg = pendulum_yaml(tmp_path / "p.yaml", 60, random_steps=16, learning_starts=16, log_interval=20,
                        save_interval=30, check_sync=True)  # check_sync: a disagreement fails the run
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(REPO)}
    cmd = [PYTHON, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node", "2", "-m", "drivesim.cli.train",
           cfg, "--run-dir", str(tmp_path / "run"), "--no-progress"]
    proc = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert proc.stdout.count("== drivesim-train summary ==") == 1  # rank 0 reports
    assert proc.stdout.count("it 60 steps 120 ") == 1  # env steps summed over the two ranks
    from policies.rl import checkpoint as ckpt

    assert [p.name for p in ckpt.list_checkpoints(tmp_path / "run" / "checkpoints")] == [
        "model_00000030.pt", "model_00000060.pt"]
