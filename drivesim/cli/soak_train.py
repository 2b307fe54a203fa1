"""Training under SIGKILL: a run killed at random moments and resumed each time.

Each round starts ``drivesim-train CONFIG --resume-or-start`` in a subprocess, waits until it has
logged progress, sleeps a random fraction of a second (with a save every few iterations, many
kills land inside a save) and sends SIGKILL. Then it checks the newest good checkpoint: at most
one save interval may be lost. A last round runs to the end. The metrics must then have one
row per logged iteration (rows past a lost checkpoint are dropped when the run resumes).
"""
from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import yaml

from policies.rl import checkpoint as ckpt
from policies.rl.run_log import read_csv

REPO = Path(__file__).resolve().parents[2]  # the folder that holds the drivesim package


def pendulum_config(iterations: int, save_interval: int) -> dict[str, Any]:
    """SAC on Pendulum-v1 from the state: a whole resume cycle costs seconds, not minutes."""
    return {"experiment": {"name": "soak", "iterations": iterations, "device": "cpu"},
            "env": {"id": "Pendulum-v1", "num_envs": 1},
            "train": {"seed": 0, "random_steps": 20, "learning_starts": 20, "log_interval": save_interval,
                      "save_interval": save_interval, "keep_checkpoints": 3,
                      "algorithm": {"batch_size": 32, "actor_lr": 1e-3, "critic_lr": 1e-3, "alpha_lr": 1e-3},
                      "policy": {"fusion": None, "actor_hidden_dims": [64, 64], "critic_hidden_dims": [64, 64]},
                      "replay": {"capacity": 20000}},
            "eval": {"enabled": False}}


def _rows(run: Path) -> list[dict]:
    return read_csv(run / "metrics.csv") if (run / "metrics.csv").exists() else []


def kill_and_resume(work: Path, kills: int, seed: int = 0, iterations: int = 800, save_interval: int = 5,
                    config: dict[str, Any] | None = None, timeout_s: float = 300.0) -> dict[str, Any]:
    """SIGKILL a training run ``kills`` times and resume it; the figures of :mod:`drivesim.cli.soak`."""
    work.mkdir(parents=True, exist_ok=True)
    cfg_path, run = work / "config.yaml", work / "run"
    cfg_path.write_text(yaml.safe_dump(config or pendulum_config(iterations, save_interval)))
    command = [sys.executable, "-m", "drivesim.cli.train", str(cfg_path), "--run-dir", str(run), "--no-progress",
               "--resume-or-start"]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(REPO)}
    rng = random.Random(seed)
    rounds: list[dict[str, int]] = []
    with open(work / "log.txt", "wb") as log:
        for _ in range(kills):
            proc = subprocess.Popen(command, cwd=REPO, env=env, stdout=log, stderr=subprocess.STDOUT)
            try:
                start_rows, t0 = len(_rows(run)), time.time()
                while time.time() - t0 < timeout_s and proc.poll() is None and len(_rows(run)) <= start_rows + 2:
                    time.sleep(0.05)
                time.sleep(rng.uniform(0.0, 1.0))
                proc.send_signal(signal.SIGKILL)
            finally:
                proc.wait()
            rows = _rows(run)
            found = ckpt.load_latest_good(run / "checkpoints")
            reached = int(rows[-1]["iteration"]) if rows else 0
            saved = int(found[1]["iteration"]) if found else 0
            rounds.append({"reached": reached, "checkpoint": saved, "lost": reached - saved})
        proc = subprocess.Popen(command, cwd=REPO, env=env, stdout=log, stderr=subprocess.STDOUT)
        try:
            code = proc.wait(timeout=timeout_s)
        finally:
            if proc.poll() is None:  # never leave a training process behind
                proc.kill()
                proc.wait()
    final = ckpt.load_latest_good(run / "checkpoints")
    iters = [int(r["iteration"]) for r in _rows(run)]
    log_text = (work / "log.txt").read_text(errors="replace")
    return {"kills": kills, "survived": sum(r["lost"] <= save_interval for r in rounds),
            "max_lost": max((r["lost"] for r in rounds), default=0), "save_interval": save_interval,
            "resumes": log_text.count("resumed from"), "final_exit_code": code,
            "final_iteration": int(final[1]["iteration"]) if final else 0, "iterations": iterations,
            "rows_unique": iters == sorted(set(iters)), "rounds": rounds,
            "temp_files_left": len(list((run / "checkpoints").glob(".*tmp*"))), "run_dir": str(run)}
