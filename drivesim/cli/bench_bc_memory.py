"""drivesim-bench bc-memory: peak memory of BC training as the dataset grows, in memory and streamed.

    drivesim-bench bc-memory --episodes 16 32 --steps 500 --window 4 --updates 50

Writes synthetic episodes with the dataset defaults' sensors (64 × 64 colour and depth, a
512-point LiDAR), then trains a small BC model on each size twice, every frame decoded in
memory and streamed (``stream_window``), each in its own process, and prints each run's peak
resident memory beside the frames' decoded size.
"""
from __future__ import annotations

import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from drivesim.cli.program import program_parser

# a small model, so that what grows with the dataset is the data, not activations
SMALL_FUSION = {"vit": {"image_size": 64, "patch_size": 16, "embed_dim": 32, "depth": 1, "num_heads": 2, "out_dim": 32},
                "densenet": {"image_size": 64, "stem_channels": 8, "growth_rate": 4, "block_layers": [1, 1],
                             "out_dim": 32},
                "pointnet2": {"num_points": 128, "levels": [{"npoint": 16, "radius": 0.4, "nsample": 8, "mlp": [16]}],
                              "global_mlp": [32], "head": [], "out_dim": 32},
                "radarnet": {"point_mlp": [16, 32], "out_dim": 32}, "scp": {"k": 16}, "rta": {"dim": 32}}
TINY_MODEL = ["policy.latent_dim=16", "policy.actor_hidden_dims=[32]", "policy.critic_hidden_dims=[32]",
              "policy.fusion_overrides=" + json.dumps(SMALL_FUSION)]
LAYOUT = ["speed", "steering", "acceleration", "command_follow", "command_left", "command_straight",
          "command_right", "junction_distance"]


def synthetic_dataset(root: Path, episodes: int, steps: int, seed: int = 0) -> int:
    """``episodes`` shards of ``steps`` frames under ``root``; returns the decoded bytes of their frames."""
    import yaml

    from drivesim.dataset import write_episode
    from drivesim.dataset.labels import LABELS

    (root / "episodes").mkdir(parents=True, exist_ok=True)
    sensors = {"rgb": {"width": 64, "height": 64}, "depth": {"width": 64, "height": 64},
               "lidar": {"num_points": 512}, "state": {"route": "command"}}
    (root / "dataset.yaml").write_text(yaml.safe_dump({"sensors": sensors}))
    rng = np.random.default_rng(seed)
    decoded = 0
    for i in range(episodes):
        obs = {"rgb": rng.integers(0, 255, (steps, 64, 64, 3), dtype=np.uint8),
               "depth": rng.uniform(1, 50, (steps, 64, 64)).astype(np.float16),
               "lidar": rng.normal(0, 10, (steps, 512, 3)).astype(np.float16),
               "state": np.tile(np.arange(8, dtype=np.float32), (steps, 1))}
        labels = {k: rng.normal(0, 1, steps).astype(np.float32) for k in LABELS}
        labels["command"] = np.zeros(steps, np.int64)
        action = rng.uniform(-1, 1, (steps, 2)).astype(np.float32)
        arrays = {"action": action, "applied_action": action, "noisy": np.zeros(steps, bool),
                  "reward": np.zeros(steps, np.float32)}
        meta = {"task": "DriveSim-LaneKeep-v0", "town": "Town01", "start": 1, "seed": i, "steps": steps,
                "state_layout": LAYOUT, "weather": None}
        write_episode(root / "episodes" / f"ep{i:04d}.h5", obs, arrays, labels, meta, compression="lzf")
        # decoded as training holds them: colour uint8, depth and LiDAR float32
        decoded += steps * (64 * 64 * 3 + 64 * 64 * 4 + 512 * 3 * 4 + 8 * 4)
    return decoded


def peak_rss(data: Path, out: Path, window: int, updates: int) -> dict:
    """Train in a fresh process; its peak RSS (MiB) and wall time."""
    cmd = [sys.executable, "-m", "drivesim.cli.bench_bc_memory", "_child", str(data), str(out), str(window),
           str(updates)]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise RuntimeError(f"BC run failed: {done.stderr[-1500:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def _peak_rss_mib() -> float:
    """This process's own peak resident memory. Linux's VmHWM belongs to the address space made
    at exec; ``ru_maxrss`` carries the parent's peak over a (v)fork + exec, so a child started by a
    large process (a long pytest run) would report the parent's figure."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _child(data: str, out: str, window: str, updates: str) -> int:
    from drivesim.cli.pretrain_driving import main as pretrain

    t0 = time.time()
    code = pretrain(["--data", data, "--out", out, f"max_updates={updates}", "val_fraction=0", "batch_size=32",
                     f"stream_window={window}", "policy.fusion=cpu", *TINY_MODEL, "--threads", "1"])
    print(json.dumps({"peak_rss_mib": _peak_rss_mib(),
                      "seconds": time.time() - t0, "code": code}))
    return code


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "_child":
        return _child(*argv[1:5])
    p = program_parser("drivesim-bench bc-memory", __doc__)
    p.add_argument("--episodes", nargs="+", type=int, default=[16, 32], help="dataset sizes, in episodes")
    p.add_argument("--steps", type=int, default=500, help="frames per episode")
    p.add_argument("--window", type=int, default=4, help="stream_window of the streamed runs")
    p.add_argument("--updates", type=int, default=50)
    p.add_argument("--json", metavar="FILE", help="also write the rows as JSON")
    args = p.parse_args(argv)
    if min(args.episodes) < 1 or args.steps < 8 or args.window < 1 or args.updates < 1:
        p.error("--episodes, --steps (>= 8), --window and --updates must be positive")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.episodes:
            data = Path(tmp) / f"data{n}"
            decoded = synthetic_dataset(data, n, args.steps)
            for window in (0, args.window):
                r = peak_rss(data, Path(tmp) / f"bc{n}_{window}", window, args.updates)
                rows.append({"episodes": n, "frames": n * args.steps, "decoded_mib": decoded / 2**20,
                             "stream_window": window, **r})
                print(f"{n:>5} episodes {n * args.steps:>7} frames, {decoded / 2**20:8.0f} MiB decoded: "
                      f"{'in memory' if not window else f'streamed ({window})':>13} peak RSS "
                      f"{r['peak_rss_mib']:7.0f} MiB in {r['seconds']:.0f} s", flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
