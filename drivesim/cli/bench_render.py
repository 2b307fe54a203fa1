"""drivesim-bench render: cost of one forward RGB+depth frame of each preset town vs a near-empty scene.

Both are measured in the same process, interleaved round by round, so machine noise hits
them alike; the printed ratio (town / ground plane) is the figure to compare (target <= 2x).
"""
from __future__ import annotations

import time

import numpy as np
from drivesim.cli.program import program_parser


def _frame_ms(renderer, xy, yaw, repeats: int) -> list[float]:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        renderer.render(xy, yaw, labels=False)
        times.append(1e3 * (time.perf_counter() - t))
    return times


def main(argv: list[str] | None = None) -> int:
    p = program_parser("drivesim-bench render", __doc__)
    p.add_argument("--towns", nargs="+", default=["Town01", "Town02", "Town03", "Town04"])
    p.add_argument("--size", type=int, default=320, help="square image size (default 320, the paper's)")
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--repeats", type=int, default=10, help="frames per round")
    args = p.parse_args(argv)
    import torch

    torch.set_num_threads(1)
    from drivesim.offline import OfflineRenderer
    from scenes import load_town

    base = OfflineRenderer(None, args.size, args.size)
    scenes = {name: (OfflineRenderer(load_town(name), args.size, args.size), load_town(name)) for name in args.towns}
    for r, town in scenes.values():  # warm-up: shader compilation and first upload
        s = town.start(1)
        _frame_ms(r, s.position, s.yaw, 2)
    _frame_ms(base, (0, 0), 0.0, 2)
    base_t: list[float] = []
    town_t: dict[str, list[float]] = {n: [] for n in scenes}
    for _ in range(args.rounds):
        base_t += _frame_ms(base, (0, 0), 0.0, args.repeats)
        for name, (r, town) in scenes.items():
            s = town.start(1)
            town_t[name] += _frame_ms(r, s.position, s.yaw, args.repeats)
    b = float(np.median(base_t))
    print(f"{'scene':<14}{'triangles':>10}{'median ms':>11}{'ratio':>8}")
    print(f"{'ground plane':<14}{2:>10}{b:>11.2f}{1.0:>8.2f}")
    worst = 0.0
    for name, (r, town) in scenes.items():
        m = float(np.median(town_t[name]))
        worst = max(worst, m / b)
        print(f"{name:<14}{sum(town.triangle_counts().values()):>10}{m:>11.2f}{m / b:>8.2f}")
    print(f"worst ratio {worst:.2f} (target <= 2.00) for {args.size}x{args.size} RGB+depth")
    return 0
