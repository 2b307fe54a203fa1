"""Behaviour digests: what LaneKeep and Follow return over 200 steps, key by key.

A refactor of the env must leave observations, rewards and infos unchanged bit for bit.
``record(task)`` rolls the scripted expert (with a deterministic steering wobble, so the car
crosses lane markings and the waypoints swing) for 200 steps with a reset half-way, and
returns one SHA-256 per key. ``python -m tests.drivesim.behaviour --write`` records the
fixture that ``test_behaviour_digests.py`` compares against.

Every key also keeps per-block means (20 steps a block): on another CPU lavapipe's JIT
rounds the pictures differently, and torch's vector kernels round some rewards in the last
bit (AMD EPYC against Intel Xeon: ``info.reward_gap`` of Follow). There the means are compared
within a tolerance instead of the digests.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import math
import platform
from pathlib import Path

import numpy as np

FIXTURE = Path(__file__).resolve().parent / "fixtures" / "behaviour_digests.json"
STEPS, RESET_AT, BLOCK = 200, 100, 20
SENSORS = {"rgb": {"width": 64, "height": 48}, "depth": {"width": 64, "height": 48},
           "lidar": {"num_points": 512, "ring_width": 48, "ring_height": 16, "horizontal_resolution_deg": 3.0,
                     "noise_std_m": 0.02, "dropoff_prob": 0.1}}
TASKS = {
    "lanekeep": ("DriveSim-LaneKeep-v0", {"town": "Town02", "start": 2, "traffic_density": 8.0}),
    "follow": ("DriveSim-Follow-v0", {"town": "Town01", "start": 1}),
}


def renderer_fingerprint() -> str:
    """What decides the rendered bits: the Mesa package and the CPU model."""
    import subprocess

    mesa = subprocess.run(["dpkg-query", "-W", "-f=${Version}", "mesa-vulkan-drivers"],
                          capture_output=True, text=True).stdout.strip()
    cpu = ""
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.exists():
        cpu = next((ln.split(":", 1)[1].strip() for ln in cpuinfo.read_text().splitlines()
                    if ln.startswith("model name")), "")
    return f"mesa {mesa}; {cpu or platform.processor()}"


def _to_numpy(x) -> np.ndarray:
    import torch

    return x.detach().cpu().numpy() if isinstance(x, torch.Tensor) else np.asarray(x)


def record(task: str) -> dict:
    """Digests (and rendered-key block means) of 200 steps of ``task``."""
    import gymnasium as gym
    import torch

    import drivesim  # noqa: F401
    from drivesim.evaluation import expert_policy

    env_id, kwargs = TASKS[task]
    env = gym.make(env_id, sensors=SENSORS, **kwargs)
    hashes: dict[str, "hashlib._Hash"] = {}
    means: dict[str, list[float]] = {}
    block: dict[str, list[float]] = {}

    def feed(prefix: str, values: dict) -> None:
        for key in sorted(values):
            arr = _to_numpy(values[key])
            hashes.setdefault(f"{prefix}{key}", hashlib.sha256()).update(
                str(arr.dtype).encode() + str(arr.shape).encode() + arr.tobytes())
            if arr.dtype.kind in "biuf":
                block.setdefault(f"{prefix}{key}", []).append(float(arr.astype(np.float64).mean()))

    def close_blocks() -> None:
        for key, values in block.items():
            means.setdefault(key, []).append(float(np.mean(values)))
        block.clear()

    obs, info = env.reset(seed=3)
    feed("obs.", obs)
    feed("reset_info.", info)
    for t in range(STEPS):
        if t == RESET_AT:
            obs, info = env.reset(seed=4)
            feed("obs.", obs)
            feed("reset_info.", info)
        action = expert_policy(obs, env).clone()
        action[:, 0] += 0.35 * math.sin(t / 6.0)
        obs, reward, terminated, truncated, info = env.step(action)
        feed("obs.", obs)
        feed("", {"reward": reward, "terminated": terminated, "truncated": truncated})
        feed("info.", info)
        if (t + 1) % BLOCK == 0:
            close_blocks()
    env.close()
    del torch
    return {"digests": {k: h.hexdigest() for k, h in sorted(hashes.items())}, "block_means": means}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", action="store_true", help=f"write {FIXTURE.name}")
    args = parser.parse_args()
    out = {"renderer": renderer_fingerprint(), "tasks": {t: record(t) for t in TASKS}}
    if args.write:
        FIXTURE.parent.mkdir(parents=True, exist_ok=True)
        FIXTURE.write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")
        print(f"wrote {FIXTURE}")
    else:
        print(json.dumps(out, indent=1, sort_keys=True))


if __name__ == "__main__":
    main()
