"""drivesim-bench collect: dataset collection frames/s beside the env's own rate, local and on Ray.

    drivesim-bench collect navigate_diverse random_towns=2 "seeds=[0]" --workers 2

Three rates over the same cells, side by side in one run: the env stepping with the dataset's
sensors and nothing recorded (the render-and-simulate ceiling, one process), then the whole
collection (the expert, labels, noise, compression, shards) in local processes and as Ray tasks,
each into a fresh folder. Frames/s of a collection is its frames over its wall time.
"""
from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path
from drivesim.cli.program import program_parser


def env_rate(cfg, frames_per_cell: int) -> float:
    """Env steps/s with ``cfg``'s sensors and a fixed gentle action, over its cells in turn."""
    import gymnasium as gym
    import torch

    import drivesim  # noqa: F401

    torch.set_num_threads(1)
    frames, seconds = 0, 0.0
    for task, town, start in sorted({k[:3] for k in cfg.episode_keys()}):
        env = gym.make(task, town=town, start=start, num_envs=1, sensors=cfg.sensors,
                       max_episode_steps=cfg.max_episode_steps, **cfg.cell_kwargs(town))
        env.reset(seed=0)
        action = torch.tensor([[0.0, 0.3]])
        t0 = time.time()
        for _ in range(frames_per_cell):
            _, _, terminated, truncated, _ = env.step(action)
            if bool(terminated[0]) or bool(truncated[0]):
                env.reset()
        seconds += time.time() - t0
        frames += frames_per_cell
        env.close()
    return frames / seconds


def collection_rate(cfg, workers: int, backend: str) -> dict:
    from drivesim.dataset import collect

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.time()
        card = collect(tmp, cfg, workers=workers, show_progress=False, backend=backend)
        wall = time.time() - t0
    return {"frames": card["frames"], "episodes": card["episodes"], "wall_s": wall,
            "frames_per_s": card["frames"] / wall, "bytes_per_frame": card["bytes_per_frame"]}


def main(argv: list[str] | None = None) -> int:
    from drivesim.cli.dataset import load_config

    p = program_parser("drivesim-bench collect", __doc__)
    p.add_argument("items", nargs="*", metavar="CONFIG | key=value", help="as drivesim-render dataset's")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--env-frames", type=int, default=300, help="frames per cell of the env-only rate")
    p.add_argument("--backends", nargs="+", choices=("local", "ray"), default=["local", "ray"])
    p.add_argument("--json", metavar="FILE", help="also write the results as JSON")
    args = p.parse_args(argv)
    if args.workers < 1 or args.env_frames < 1:
        p.error("--workers and --env-frames must be >= 1")
    cfg = load_config(args.items)  # a bad key: ValueError, one line (drivesim-bench prints it, exit 2)
    rows = {"env_only_frames_per_s": env_rate(cfg, args.env_frames)}
    print(f"env only (1 process):          {rows['env_only_frames_per_s']:7.1f} frames/s", flush=True)
    for backend in args.backends:
        r = collection_rate(cfg, args.workers, backend)
        rows[backend] = r
        print(f"collection, {backend:>5} ({args.workers} workers): {r['frames_per_s']:7.1f} frames/s "
              f"({r['frames']} frames, {r['episodes']} episodes in {r['wall_s']:.0f} s, "
              f"{r['bytes_per_frame'] / 1024:.1f} KiB/frame)", flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps({"items": args.items, "workers": args.workers, **rows}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
