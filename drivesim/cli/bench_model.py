"""Benchmark the fusion model: parameters and ms for forward / forward+backward.

Per encoder and for the full fusion model, for the named configs, at batch 1 and 32; plus
farthest point sampling 4096 -> 512 points at batch 32. ``drivesim-bench model ...`` calls
:func:`main` with the remaining arguments.
"""
from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from pathlib import Path
from typing import Any, Callable, Sequence

import torch
import torch.nn as nn

from policies.configs import NAMED_CONFIGS, FusionConfig, get_config
from policies.encoders import build_encoder
from policies.encoders.point_ops import farthest_point_sample
from policies.fusion.model import FusionModel
from drivesim.cli.output_paths import require_writable
from drivesim.cli.program import program_parser

def make_obs(cfg: FusionConfig, batch: int, seed: int = 0) -> dict[str, torch.Tensor]:
    """A synthetic observation batch in the env's layout (uint8 HWC RGB, metres, xyz), at the
    config's own image size and point count, so no resizing / resampling is timed."""
    g = torch.Generator().manual_seed(seed)
    obs = {}
    if cfg.vit is not None:
        s = cfg.vit.image_size
        obs["rgb"] = torch.randint(0, 256, (batch, s, s, 3), dtype=torch.uint8, generator=g)
    if cfg.densenet is not None:
        s = cfg.densenet.image_size
        obs["depth"] = torch.rand(batch, s, s, generator=g) * cfg.densenet.max_depth
    if cfg.pointnet2 is not None:
        obs["lidar"] = torch.randn(batch, cfg.pointnet2.num_points, 3, generator=g) * 15.0
    return obs


def time_call(fn: Callable[[], Any], min_time: float, max_reps: int, min_reps: int = 3) -> tuple[float, float]:
    """(min, median) ms of ``fn`` after one warm-up call, over ``min_time`` s or ``max_reps``.

    The minimum is the headline figure: on a shared two-core VM the throughput swings several
    fold from second to second, and the minimum is the least disturbed estimate.
    """
    t0 = time.perf_counter()
    fn()
    first = time.perf_counter() - t0
    reps = int(max(min_reps, min(max_reps, min_time / max(first, 1e-6))))
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    times.sort()
    return 1000.0 * times[0], 1000.0 * times[len(times) // 2]


def machine_gauge(min_time: float = 0.5) -> float:
    """GFLOP/s of a 512^3 float32 matmul: tells how fast the machine was during the run."""
    a = torch.randn(512, 512)
    best, _ = time_call(lambda: a @ a, min_time, 200)
    return 2 * 512 ** 3 / (best / 1000.0) / 1e9


def bench_module(module: nn.Module, inputs: Callable[[int], Any], batch: int, min_time: float,
                 max_reps: int, min_reps: int = 3) -> tuple[tuple[float, float], tuple[float, float]]:
    """(forward, forward+backward) (min, median) ms in training mode; inputs made outside."""
    module.train()
    x = inputs(batch)

    def fwd() -> None:
        with torch.no_grad():
            module(x)

    def fwd_bwd() -> None:
        module.zero_grad(set_to_none=True)
        module(x).sum().backward()

    return time_call(fwd, min_time, max_reps, min_reps), time_call(fwd_bwd, min_time, max_reps, min_reps)


def run(configs: Sequence[str], batches: Sequence[int], min_time: float, max_reps: int,
        min_reps: int = 3, log: Callable[[str], None] = print) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []
    for name in configs:
        cfg = get_config(name)
        parts: list[tuple[str, nn.Module, Callable[[int], Any]]] = []
        for m in cfg.modalities:
            enc = build_encoder(m, cfg.encoder(m))
            parts.append((enc.name, enc, lambda b, m=m, cfg=cfg: make_obs(cfg, b)[m]))
        parts.append((f"fusion[{cfg.fusion}]", FusionModel(cfg), lambda b, cfg=cfg: make_obs(cfg, b)))
        for part, module, inputs in parts:
            params = sum(p.numel() for p in module.parameters())
            for b in batches:
                fwd, fwd_bwd = bench_module(module, inputs, b, min_time, max_reps, min_reps)
                row = {"config": name, "part": part, "params": params, "batch": b,
                       "forward_ms": round(fwd[0], 2), "forward_backward_ms": round(fwd_bwd[0], 2),
                       "forward_ms_median": round(fwd[1], 2),
                       "forward_backward_ms_median": round(fwd_bwd[1], 2)}
                rows.append(row)
                log(f"{name:6s} {part:16s} params {params:>11,d}  batch {b:3d}  "
                    f"fwd {fwd[0]:9.2f} ms (median {fwd[1]:9.2f})  "
                    f"fwd+bwd {fwd_bwd[0]:9.2f} ms (median {fwd_bwd[1]:9.2f})")
    return rows


def bench_fps(batch: int, n_in: int, n_out: int, min_time: float, max_reps: int) -> tuple[float, float]:
    xyz = torch.randn(batch, n_in, 3, generator=torch.Generator().manual_seed(0))
    return time_call(lambda: farthest_point_sample(xyz, n_out), min_time, max_reps)


def build_parser() -> argparse.ArgumentParser:
    p = program_parser("drivesim-bench model", __doc__)
    p.add_argument("--configs", nargs="+", default=["cpu", "paper"], choices=sorted(NAMED_CONFIGS),
                   help="named configs to measure (default: cpu paper)")
    p.add_argument("--batch-sizes", nargs="+", type=int, default=[1, 32], help="default: 1 32")
    p.add_argument("--threads", type=int, default=2, help="torch intra-op threads (default 2)")
    p.add_argument("--min-time", type=float, default=1.0,
                   help="repeat each measurement for about this many seconds (default 1)")
    p.add_argument("--max-reps", type=int, default=20, help="at most this many timed repeats")
    p.add_argument("--min-reps", type=int, default=3, help="at least this many timed repeats (default 3)")
    p.add_argument("--fps", nargs=3, type=int, default=[32, 4096, 512], metavar=("BATCH", "N_IN", "N_OUT"),
                   help="farthest point sampling case (default: 32 4096 512)")
    p.add_argument("--csv", type=Path, metavar="FILE", help="also write the rows to this CSV file")
    p.add_argument("--json", type=Path, metavar="FILE", help="also write all results to this JSON file")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    for flag, path in (("--csv", args.csv), ("--json", args.json)):
        if path is not None:
            require_writable("drivesim-bench model", flag, path.parent)
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    gauge = machine_gauge()
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads; "
          f"machine gauge: 512^3 matmul at {gauge:.0f} GFLOP/s")
    print("times: minimum over repeats (median in brackets), training mode, config-sized inputs")
    fb, fi, fo = args.fps
    fps_ms = bench_fps(fb, fi, fo, args.min_time, args.max_reps)
    print(f"farthest point sampling {fi} -> {fo} points, batch {fb}: {fps_ms[0]:.2f} ms "
          f"(median {fps_ms[1]:.2f})")
    rows = run(args.configs, args.batch_sizes, args.min_time, args.max_reps, args.min_reps)
    gauge_end = machine_gauge()
    print(f"machine gauge at the end: {gauge_end:.0f} GFLOP/s")
    if args.csv:
        args.csv.parent.mkdir(parents=True, exist_ok=True)
        with args.csv.open("w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"threads": args.threads, "fps_ms_min": fps_ms[0],
                                         "fps_ms_median": fps_ms[1], "fps_case": args.fps,
                                         "gauge_gflops": [gauge, gauge_end], "rows": rows}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
