"""BC and dataset collection under SIGKILL: each killed at random moments and resumed each time.

``bc``: ``drivesim-pretrain --resume-or-start`` on a small synthetic dataset (frames of random
pixels, depth, points and actions; a tiny fusion model), SIGKILLed ``kills`` times, each at a
random moment after the run has saved one more resume point, then run to its end; its ``bc.pt`` is compared with an uninterrupted run's (one torch
thread each): the weights must be bit-identical. The resume point's update count at each
restart shows what a kill lost (at most one ``save_interval``).

``dataset``: ``drivesim-render dataset`` of short, small-sensor episodes, SIGKILLed at a random
moment after each run has written one more episode, and run again; at the end every shard must read as a whole episode (none half
written under its final name), no temp file may remain, the card must count every episode, and
each shard's arrays must equal an uninterrupted collection's.
"""
from __future__ import annotations

import hashlib
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
import yaml

REPO = Path(__file__).resolve().parents[2]  # the folder that holds the drivesim package
TINY_BC = {"epochs": 12, "batch_size": 8, "lr": 1.0e-3, "save_interval": 3, "val_fraction": 0.0, "seed": 1,
           "policy": {"fusion": "cpu", "latent_dim": 16, "actor_hidden_dims": [32], "critic_hidden_dims": [32],
                      "fusion_overrides": {
                          "vit": {"image_size": 32, "patch_size": 16, "embed_dim": 32, "depth": 1, "num_heads": 2,
                                  "mlp_ratio": 2.0, "dropout": 0.0, "out_dim": 32},
                          "densenet": {"image_size": 32, "stem_channels": 8, "stem_kernel": 3, "stem_stride": 2,
                                       "stem_pool": False, "growth_rate": 4, "block_layers": [1, 1], "bn_size": 2,
                                       "out_dim": 32},
                          "pointnet2": {"num_points": 64, "levels": [{"npoint": 16, "radius": 0.4, "nsample": 8,
                                                                      "mlp": [16]}],
                                        "global_mlp": [32], "head": [], "dropout": 0.0, "out_dim": 32},
                          "scp": {"k": 16}, "rta": {"dim": 32}}}}
SMALL_SENSORS = {"rgb": {"width": 32, "height": 32}, "depth": {"width": 32, "height": 32},
                 "lidar": {"num_points": 64, "channels": 8, "horizontal_resolution_deg": 4.0, "ring_width": 32,
                           "ring_height": 8}}


def synthetic_dataset(root: Path, episodes: int = 3, steps: int = 40, seed: int = 0) -> Path:
    """Shards of random frames shaped as the tiny model reads them (no scene is rendered)."""
    from drivesim.dataset import write_episode
    from drivesim.sensors.suite import SensorSuiteConfig
    from policies.pretrain.driving_model import AUX_LABELS

    rng = np.random.default_rng(seed)
    (root / "episodes").mkdir(parents=True, exist_ok=True)
    (root / "dataset.yaml").write_text(yaml.safe_dump({"sensors": SMALL_SENSORS}))  # what the CLI reads
    layout = list(SensorSuiteConfig.from_dict(SMALL_SENSORS).state.layout())
    for i in range(episodes):
        n = steps
        obs = {"rgb": rng.integers(0, 255, (n, 32, 32, 3), dtype=np.uint8),
               "depth": rng.uniform(1, 20, (n, 32, 32)).astype(np.float16),
               "lidar": rng.normal(0, 5, (n, 64, 3)).astype(np.float16),
               "state": rng.normal(0, 1, (n, len(layout))).astype(np.float32)}
        action = rng.uniform(-1, 1, (n, 2)).astype(np.float32)
        labels = {k: rng.normal(0, 1, n).astype(np.float32) for k in AUX_LABELS}
        labels.update(speed=np.zeros(n, np.float32), command=np.zeros(n, np.int64))
        arrays = {"action": action, "applied_action": action, "noisy": np.zeros(n, bool),
                  "reward": np.zeros(n, np.float32)}
        meta = {"task": "DriveSim-LaneKeep-v0", "town": "Town01", "start": 1, "seed": i, "steps": n,
                "state_layout": layout}
        write_episode(root / "episodes" / f"ep{i}.h5", obs, arrays, labels, meta)
    return root


def _run(command: Sequence[str], log: Any, kill_after: float | None,
         progressed: Callable[[], bool] | None = None) -> int:
    """Run ``command``; SIGKILL it ``kill_after`` seconds in (None: let it finish), counted from
    when ``progressed()`` first holds, if given (so the kill lands mid-run, not at start-up)."""
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(REPO)}
    proc = subprocess.Popen(command, cwd=REPO, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        if kill_after is None:
            return proc.wait(timeout=900)
        deadline = time.time() + 900
        while progressed is not None and not progressed() and proc.poll() is None and time.time() < deadline:
            time.sleep(0.02)
        try:
            return proc.wait(timeout=kill_after)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
            return -9
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def _saved_since(path: Path) -> Callable[[], bool]:
    """Whether ``path`` was written after this call (a new resume point)."""
    before = path.stat().st_mtime_ns if path.exists() else 0
    return lambda: path.exists() and path.stat().st_mtime_ns != before


def _updates_at_resume_point(out: Path) -> int:
    from policies.safe_files import load_torch_data

    try:
        return int(load_torch_data(out / "resume.pt")["progress"]["updates"])
    except (OSError, KeyError, RuntimeError, ValueError):
        return 0


def kill_and_resume_bc(work: Path, kills: int, seed: int = 0) -> dict[str, Any]:
    """SIGKILL a small BC run ``kills`` times, resume it to its end, compare with an uninterrupted run."""
    from policies.rl.bc_file import read_bc_file

    work.mkdir(parents=True, exist_ok=True)
    data = synthetic_dataset(work / "data", seed=seed)
    (work / "bc.yaml").write_text(yaml.safe_dump(TINY_BC))
    base = [sys.executable, "-m", "drivesim.cli.pretrain", "--dataset", "drivesim", "--data", str(data), "--threads", "1"]
    rng = random.Random(seed)
    t0 = time.time()
    with open(work / "log.txt", "wb") as log:
        _run([*base, str(work / "bc.yaml"), "--out", str(work / "whole")], log, None)
        reference = read_bc_file(work / "whole" / "bc.pt")["state_dict"]
        one_run = time.time() - t0
        resumed_at, killed = [], 0
        for _ in range(kills):
            resumed_at.append(_updates_at_resume_point(work / "killed"))
            # killed at a random moment after the run has saved once more: mid-training, never at start-up
            code = _run([*base, str(work / "bc.yaml"), "--out", str(work / "killed"), "--resume-or-start"], log,
                        rng.uniform(0.0, 0.05) * one_run, _saved_since(work / "killed" / "resume.pt"))
            killed += code == -9
        final = _run([*base, str(work / "bc.yaml"), "--out", str(work / "killed"), "--resume-or-start"], log, None)
    got = read_bc_file(work / "killed" / "bc.pt")["state_dict"] if final == 0 else {}
    import torch

    identical = bool(got) and set(got) == set(reference) and all(torch.equal(got[k], reference[k]) for k in reference)
    left = sorted(p.name for p in (work / "killed").iterdir() if ".tmp" in p.name)
    return {"kills": kills, "killed_mid_run": killed, "final_exit_code": final, "bit_identical": identical,
            "resume_points_at_restart": resumed_at, "monotonic": resumed_at == sorted(resumed_at),
            "save_interval": TINY_BC["save_interval"], "temp_files_left": left}


def _shard_digest(path: Path) -> str:
    """SHA-256 of an episode shard's arrays (not of the HDF5 file, whose bytes carry timestamps)."""
    from drivesim.dataset import read_episode

    h = hashlib.sha256()

    def add(prefix: str, tree: Any) -> None:
        if isinstance(tree, dict):
            for k in sorted(tree):
                add(f"{prefix}/{k}", tree[k])
        elif isinstance(tree, np.ndarray):
            h.update(prefix.encode() + np.ascontiguousarray(tree).tobytes())

    add("", read_episode(path))
    return h.hexdigest()


def _shards_since(root: Path) -> Callable[[], bool]:
    """Whether ``root`` holds more finished shards than at this call (one more episode written)."""
    from drivesim.dataset import list_episodes

    before = len(list_episodes(root)) if root.exists() else 0
    return lambda: root.exists() and len(list_episodes(root)) > before


def kill_and_resume_dataset(work: Path, kills: int, seed: int = 0, episodes: int | None = None,
                            max_episode_steps: int = 20) -> dict[str, Any]:
    """SIGKILL a small collection ``kills`` times, each at a random moment after it has written one
    more episode (so mid-collection), and run it again; compare with an uninterrupted one.
    ``episodes`` defaults to ``kills + 2``."""
    from drivesim.dataset import list_episodes, read_meta

    episodes = kills + 2 if episodes is None else episodes
    work.mkdir(parents=True, exist_ok=True)
    config = {"towns": ["Town02"], "starts": [1], "seeds": list(range(episodes)), "max_episode_steps": max_episode_steps,
              "sensors": SMALL_SENSORS}
    (work / "dataset.yaml").write_text(yaml.safe_dump(config))
    base = [sys.executable, "-m", "drivesim.cli.render", "dataset", str(work / "dataset.yaml"), "--workers", "1",
            "--no-progress"]
    rng = random.Random(seed)
    with open(work / "log.txt", "wb") as log:
        _run([*base, "--out", str(work / "whole")], log, None)
        killed = 0
        for _ in range(kills):
            # an episode here takes about a second once the scene is built: 0-0.3 s after a shard is mid-episode
            killed += _run([*base, "--out", str(work / "killed")], log, rng.uniform(0.0, 0.3),
                           _shards_since(work / "killed")) == -9
        final = _run([*base, "--out", str(work / "killed")], log, None)
    shards = list_episodes(work / "killed")
    whole = {p.name: _shard_digest(p) for p in list_episodes(work / "whole")}
    readable = 0
    for p in shards:
        try:
            read_meta(p)
            readable += 1
        except Exception:  # noqa: BLE001  a half-written shard under its final name
            pass
    card = yaml.safe_load((work / "killed" / "card.json").read_text()) if (work / "killed" / "card.json").is_file() else {}
    left = sorted(p.name for p in (work / "killed").rglob("*") if ".tmp" in p.name or p.name.startswith(".~"))
    return {"kills": kills, "killed_mid_run": killed, "final_exit_code": final, "episodes": len(shards),
            "episodes_expected": episodes, "shards_readable": readable, "card_episodes": card.get("episodes"),
            "same_as_uninterrupted": {p.name: _shard_digest(p) for p in shards} == whole, "temp_files_left": left}
