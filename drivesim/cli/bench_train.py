"""Benchmark training throughput of a config: env steps/s and updates/s of variants side by side.

Each variant is the config with dotted overrides, trained for ``--iterations`` iterations in its
own process (``drivesim-train ... --no-eval``); the variants take turns over ``--rounds`` rounds
so that machine noise hits every one alike. The rates are measured from the run's metrics rows
between the first row with updates and the last (the steady state: rendering, updating and, with
``train.overlap_collection``, both at once), and the whole run's wall time is shown beside them.
``drivesim-bench train ...`` calls :func:`main`.

    drivesim-bench train lanekeep_cmd_cpu --no-pretrained --variant overlap=train.overlap_collection=true
"""
from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Sequence

from policies.rl.run_log import read_csv
from drivesim.cli.program import program_parser

#: what ``--no-pretrained`` sets: random weights and no datasets, at the same cost per step
NO_PRETRAINED = ["train.policy.pretrained=null", "train.policy.pretrained_actor=false", "train.policy.residual_scale=0",
                 "train.algorithm.bc_weight=0", "train.prior_data.paths=[]", "train.prior_data.critic_updates=0"]


def steady_rates(metrics_csv: Path) -> tuple[float, float]:
    """(env steps/s, updates/s) between the first metrics row with updates and the last."""
    rows = [r for r in read_csv(metrics_csv) if int(r["updates"]) > 0]
    if len(rows) < 2:
        raise ValueError(f"{metrics_csv}: fewer than two metrics rows with updates; raise --iterations")
    first, last = rows[0], rows[-1]
    wall = float(last["wall_time_s"]) - float(first["wall_time_s"])
    return ((int(last["env_steps"]) - int(first["env_steps"])) / wall,
            (int(last["updates"]) - int(first["updates"])) / wall)


def run_once(config: str, overrides: list[str], iterations: int, out: Path) -> tuple[float, float, float]:
    """Train one variant; returns (env steps/s, updates/s, the process's wall seconds)."""
    cmd = [sys.executable, "-m", "drivesim.cli.train", config, "--run-dir", str(out), "--no-eval", "--no-progress",
           f"experiment.iterations={iterations}", f"train.save_interval={iterations}", *overrides]
    t0 = time.time()
    proc = subprocess.run(cmd, capture_output=True, text=True, env={**os.environ, "PYTHONUNBUFFERED": "1"})
    if proc.returncode != 0:
        raise ValueError(f"{' '.join(overrides) or 'base'}: drivesim-train exited {proc.returncode}: "
                         f"{(proc.stderr or proc.stdout).strip().splitlines()[-1:]}")
    return (*steady_rates(out / "metrics.csv"), time.time() - t0)


def main(argv: Sequence[str] | None = None) -> int:
    p = program_parser("drivesim-bench train", __doc__)
    p.add_argument("config", help="a training config (file or shipped name)")
    p.add_argument("--variant", action="append", default=[], metavar="NAME=OVERRIDE[,OVERRIDE]",
                   help="a variant beside `base` (the config as given; repeatable)")
    p.add_argument("overrides", nargs="*", metavar="KEY=VALUE", help="an override for every variant, dotted")
    p.add_argument("--iterations", type=int, default=1500)
    p.add_argument("--rounds", type=int, default=2)
    p.add_argument("--no-pretrained", action="store_true", help=f"every variant with {' '.join(NO_PRETRAINED)}")
    args = p.parse_args(argv)
    common = [*args.overrides, *(NO_PRETRAINED if args.no_pretrained else [])]
    variants = {"base": list(common)}
    for item in args.variant:
        name, _, over = item.partition("=")
        variants[name] = [*common, *(o for o in over.split(",") if o)]
    results: dict[str, list[tuple[float, float, float]]] = {name: [] for name in variants}
    with tempfile.TemporaryDirectory(prefix="drivesim-bench-train-") as tmp:
        for r in range(args.rounds):
            for name, overrides in variants.items():
                results[name].append(run_once(args.config, overrides, args.iterations, Path(tmp) / f"{name}{r}"))
                print(f"round {r + 1} {name}: {results[name][-1][0]:.2f} env steps/s, "
                      f"{results[name][-1][1]:.2f} updates/s", flush=True)
    base = statistics.median(x[0] for x in results["base"])
    print(f"\ntraining throughput of {args.config}, {args.iterations} iterations per run, {args.rounds} "
          f"interleaved rounds (medians; steady state after the first update)")
    print("| variant | env steps/s | updates/s | wall s per run | env steps/s vs base |\n|---|---|---|---|---|")
    for name, xs in results.items():
        steps, updates, wall = (statistics.median(x[i] for x in xs) for i in range(3))
        print(f"| {name} | {steps:.2f} | {updates:.2f} | {wall:.0f} | {steps / base:.2f}x |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
