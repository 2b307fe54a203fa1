"""drivesim-eval curve: a run's held-out learning curve, its checkpoints driven on unseen towns.

    drivesim-eval curve runs/lanekeep_frozen_sac_cpu --every 10000 --workers 2 --out runs/curve/frozen
    drivesim-eval curve s0=runs/sac_s0 s1=runs/sac_s1 s2=runs/sac_s2 --every 10000 --out runs/curve/sac

Each run directory (``drivesim-train``'s: ``config.yaml`` and ``checkpoints/``) gives the
checkpoints at or past every ``--every`` env steps, and its newest; each is driven over the grid
(by default the run's ``eval:`` towns × starts) and tabled as ``<out>/<run>/step_<env steps>.csv``.
It resumes: a point already tabled is not driven again, so a curve can be driven in chunks while a
run still trains. Then ``curve.md``, ``curve.csv`` and ``curve.png``: each run's points, and the
finished runs together ("k of n runs reach --target"); a run short of its budget is drawn dashed
and never counted. The baselines (``--baselines``; default the run's ``eval.baselines``) are driven
once on the same grid, step cap included, and tabled beside the points: the expert's row is the
most a point can reach there. A town the run trained or was selected on is refused (``--allow-seen`` to
drive it anyway, reported so).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from drivesim.cli.program import program_parser, start_or_random
from policies.heldout_curve import BASELINE_DIR

PROG = "drivesim-eval curve"


def _labelled(item: str) -> tuple[str, str]:
    label, sep, path = item.partition("=")
    return (label, path) if sep and label else (Path(item).name, item)


def main(argv: list[str] | None = None) -> int:
    from policies.evaluation import BASELINES

    p = program_parser(PROG, __doc__)
    p.add_argument("runs", nargs="+", metavar="RUN", help="a drivesim-train run directory, or label=directory")
    p.add_argument("--every", type=int, default=None, help="env steps between points (default: every checkpoint)")
    p.add_argument("--towns", nargs="+", help="default: the run's eval.towns")
    p.add_argument("--starts", nargs="+", type=start_or_random, help="default: the run's eval.starts")
    p.add_argument("--episodes", type=int, default=None, help="episodes per cell (default: the run's eval.episodes)")
    p.add_argument("--seed", type=int, default=0, help="traffic seed of each cell's first episode")
    p.add_argument("--max-episode-steps", type=int, default=None, help="default: the run's eval.max_episode_steps")
    p.add_argument("--target", type=float, default=0.8, help="the route completion the summary counts runs reaching")
    p.add_argument("--baselines", nargs="*", choices=BASELINES, default=None,
                   help="driven once on the same grid (default: the first run's eval.baselines; none: give it empty)")
    p.add_argument("--workers", type=int, default=1, help="cells run in this many processes (one core each)")
    p.add_argument("--out", required=True, help="folder: the points, curve.md, curve.csv, curve.png, curve.json")
    p.add_argument("--tables-only", action="store_true", help="drive nothing: rewrite the tables from the points")
    p.add_argument("--allow-seen", action="store_true", help="drive towns the run trained on (reported so)")
    p.add_argument("--no-progress", action="store_true")
    args = p.parse_args(argv)
    for flag, value in (("--every", args.every), ("--episodes", args.episodes), ("--workers", args.workers),
                        ("--max-episode-steps", args.max_episode_steps)):
        if value is not None and value < 1:
            p.error(f"{flag} must be >= 1")
    if not 0 < args.target <= 1:
        p.error("--target must be in (0, 1]")
    labelled = [_labelled(item) for item in args.runs]
    labels = [label for label, _ in labelled]
    if len(set(labels)) < len(labels):
        p.error(f"two runs share a label ({', '.join(labels)}); name them label=directory")
    if BASELINE_DIR in labels:
        p.error(f"a run may not be labelled {BASELINE_DIR!r} (the baselines' folder); name it label=directory")
    from drivesim.cli.output_paths import require_writable

    out = Path(args.out)
    require_writable(PROG, "--out", out)
    return _run(args, labelled, out)


def _run(args: argparse.Namespace, labelled: list[tuple[str, str]], out: Path) -> int:
    import torch

    import drivesim  # noqa: F401  (registers the envs)
    from drivesim.evaluation import curve_report
    from drivesim.evaluation.rollout import EvaluationInterrupted, check_env_id, check_grid
    from policies import heldout_curve as hc
    from policies.evaluation import BASELINES
    from policies.rl.checkpoint import CheckpointError

    torch.set_num_threads(1)
    try:
        runs = [hc.read_run(label, path) for label, path in labelled]
        grids = {r.label: hc.run_grid(r, args.towns, args.starts, args.episodes, args.seed, args.max_episode_steps)
                 for r in runs}
        grid = grids[runs[0].label]
        for label, other in grids.items():
            if other != grid:
                raise hc.CurveError(f"run {label}: its eval grid differs from {runs[0].label}'s; give --towns "
                                    "--starts --episodes --max-episode-steps to drive both on one")
        check_env_id(grid.env_id)
        check_grid(list(grid.towns), list(grid.starts))
        seen = {r.label: hc.seen_towns(r.checkpoints[-1].path, grid.towns) for r in runs}
        if not args.allow_seen:
            for label, towns in seen.items():
                if towns:
                    raise hc.CurveError(f"run {label} trained or was selected on {', '.join(towns)} (or records "
                                        "nothing): not held out; --allow-seen to drive them anyway")
        hc.start_record(out, grid, runs)
        baselines = hc.baseline_names(runs[0]) if args.baselines is None else list(args.baselines)
        unknown = [b for b in baselines if b not in BASELINES]
        if unknown:
            raise hc.CurveError(f"{runs[0].directory}: eval.baselines names {', '.join(unknown)}; "
                                f"a curve's baselines are {', '.join(BASELINES)}")
    except (ValueError, OSError) as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return 2
    code = 0
    for name in baselines if not args.tables_only else []:
        if hc.baseline_file(out, name).is_file():
            continue
        try:
            print(f"{name}: {hc.drive_baseline(name, grid, out, args.workers, not args.no_progress)}", flush=True)
        except EvaluationInterrupted:
            print(f"\n{PROG}: interrupted: the points tabled so far stand; run it again to go on", file=sys.stderr)
            return 130
        except ValueError as e:
            print(f"{PROG}: baseline {name}: {e}", file=sys.stderr)
            code = 1
    todo = _points_left(runs, args.every, out) if not args.tables_only else []
    print(f"{PROG}: {len(todo)} point(s) to drive on {len(grid.towns)} town(s) x {len(grid.starts)} start(s) x "
          f"{grid.episodes} episode(s); points in {out}", flush=True)
    for run, c in todo:
        try:
            path = hc.drive_point(run, c, grid, out, args.workers, not args.no_progress)
        except EvaluationInterrupted:
            print(f"\n{PROG}: interrupted: the points tabled so far stand; run it again to go on", file=sys.stderr)
            code = 130
            break
        except (ValueError, CheckpointError) as e:
            print(f"{PROG}: {run.label} at {c.env_steps:,} env steps: {e}", file=sys.stderr)
            code = 1
            continue
        print(f"{run.label}: {c.env_steps:,} env steps ({c.path.name}) -> {path}", flush=True)
    grid_text = (f"{grid.env_id} on {', '.join(grid.towns)} x starts {', '.join(map(str, grid.starts))} x "
                 f"{grid.episodes} episode(s)" + (f", at most {grid.max_episode_steps} steps" if grid.max_episode_steps
                                                  else "") +
                 ("; seen towns driven: " + "; ".join(f"{k}: {', '.join(v)}" for k, v in seen.items() if v)
                  if any(seen.values()) else ""))
    budgets = {r.label: f"at {r.checkpoints[-1].iteration:,} of {r.budget_iterations:,} iterations" for r in runs}
    _, md, png = curve_report.write_curve(out, {r.label: r.finished for r in runs}, grid_text, args.target, budgets)
    print(md.read_text())
    print(f"curve: {md}, {out / 'curve.csv'}" + (f", {png}" if png else ""))
    return code


def _points_left(runs, every: int | None, out: Path) -> list:
    """The points not yet tabled, step-major (every run's first, then every run's second...), so a
    curve driven in chunks covers its runs evenly."""
    from policies import heldout_curve as hc

    per_run = [[(r, c) for c in hc.pick(r.checkpoints, every) if not hc.point_file(out, r, c).is_file()]
               for r in runs]
    order = []
    for i in range(max((len(x) for x in per_run), default=0)):
        order += [x[i] for x in per_run if i < len(x)]
    return order


if __name__ == "__main__":
    sys.exit(main())
