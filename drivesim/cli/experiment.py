"""drivesim-experiment: run a grid of variants × training seeds × evaluation cells, resumably,
and write its tables: intervals where the seeds allow them, paired tests, provenance.

    drivesim-experiment run GRID.yaml                  # local processes (grid.workers at once)
    drivesim-experiment run GRID.yaml --allow-dirty    # uncommitted changes: recorded, and said in the report
    drivesim-experiment run GRID.yaml --at-pin         # go on from a later checkout with the pinned code
    drivesim-experiment run GRID.yaml --backend ray --address auto   # each run a Ray task
    drivesim-experiment status GRID.yaml               # done / running / left / failed, ETA
    drivesim-experiment report GRID.yaml --out runs/reports   # runs/reports/<grid name>.md, ...
    drivesim-experiment rebuild GRID.yaml --at-pin     # make lost models again, checked against the ledger

GRID is a YAML file or a shipped grid's name (``drivesim/experiments/grids``); see
``drivesim/experiments/config.py`` for its keys. A killed grid continues where it stopped when run
again: finished steps are never redone, a failed step is retried (``retries``), and a run that
still fails is reported with its log while the others go on (the next ``run`` tries it again).
``rebuild`` (``--runs variant/seed<k> ...``, default every recorded run) runs a finished run's
training steps again where its run directory was lost, on the pinned code, and fails unless each
model its evaluation read comes out with the recorded bytes or drives the ledger's table again.
"""
from __future__ import annotations

import shlex
import signal
import sys
from pathlib import Path
from drivesim.cli.program import program_parser

#: where a checkout keeps its shipped grids: today's layout, then the one before the programs
#: moved under ``drivesim`` (a grid pinned to an older commit reads its grid file there)
GRID_DIRS = ("drivesim/experiments/grids", "experiments/grids")
#: the policies an evaluation drives without a model file
BASELINE_POLICIES = ("expert", "random")


def _status(grid) -> int:
    from drivesim.experiments.runner import plan, run_seconds, run_state

    runs = plan(grid)
    states = {r: run_state(grid, r) for r in runs}
    for run, state in states.items():
        extra = f" ({run_seconds(grid, run):.0f} s)" if state == "done" else ""
        if state == "failed":
            extra = f" (log: {run.run_dir})"
        print(f"  {run.label:<40} {state}{extra}")
    counts = {s: list(states.values()).count(s) for s in ("done", "running", "left", "failed")}
    done = [r for r, s in states.items() if s == "done"]
    eta = ""
    if done and counts["left"] + counts["running"]:
        per_run = sum(run_seconds(grid, r) for r in done) / len(done)
        eta = f"; about {per_run * (counts['left'] + counts['running']) / grid.workers / 60:.0f} min left " \
              f"at {grid.workers} run(s) at once"
    print(f"{grid.name}: " + ", ".join(f"{n} {s}" for s, n in counts.items()) + eta)
    return 0


def _absent_model(grid) -> str | None:
    """The first run left to do whose variant trains nothing and names a model that is not there
    (a reading of another grid's models before they exist): said before any work starts."""
    from drivesim.experiments.runner import plan, run_state

    for run in plan(grid):
        variant = grid.variants[run.variant]
        spec = variant.policy.format(seed=run.seed, run_dir=run.run_dir, variant=run.variant,
                                     grid_dir=grid.grid_dir).partition("#")[0]  # '#blind=...' is not the path
        if variant.steps or spec in BASELINE_POLICIES or run_state(grid, run) not in ("left", "failed"):
            continue
        if not Path(spec).exists():
            return f"variants.{run.variant}.policy: {spec} does not exist, and the variant has no steps to make it"
    return None


def _pinned_grid(grid, grid_arg: str):
    """The pinned commit's worktree and the grid as that commit ships it (a shipped grid's file
    may have changed since), keeping the workers asked for here."""
    from drivesim.experiments.config import load_grid
    from drivesim.experiments.provenance import pinned_checkout

    code_dir = pinned_checkout(grid.results_dir, Path("runs/code"))
    if not Path(grid_arg).is_file():
        workers = grid.workers
        grid = load_grid(next(p for p in (code_dir / d / f"{grid.name}.yaml" for d in GRID_DIRS) if p.is_file()))
        grid.workers = workers
    return code_dir, grid


def _rebuild(grid, args) -> int:
    """``rebuild``: each chosen run's models made again and checked against the ledger's digests."""
    from drivesim.experiments.provenance import ProvenanceError, code_state, read_pin, same_code
    from drivesim.experiments.rebuild import rebuild_run, to_rebuild
    from drivesim.experiments.runner import STOP, output_dirs, stop

    try:
        runs = to_rebuild(grid, args.runs)
        code_dir = None
        if args.at_pin:
            code_dir, grid = _pinned_grid(grid, args.grid)
        elif not args.allow_other_code:
            pinned = read_pin(grid.results_dir)
            if pinned is None or not same_code(pinned, code_state(output_dirs(grid), None)):
                raise ProvenanceError(f"{grid.name}: this checkout is not the grid's pinned code; pass --at-pin "
                                      "(the digests can only match on the code that made them)")
    except (ValueError, RuntimeError) as e:
        print(f"drivesim-experiment: error: {e}", file=sys.stderr)
        return 2
    signal.signal(signal.SIGTERM, lambda signum, frame: stop(signum))
    bad = 0
    for run in runs:
        if STOP.is_set():
            break
        result = rebuild_run(grid, run, code_dir=code_dir)
        detail = "".join(f"; {p}: {(now or 'missing')[:16]}, recorded {want[:16]}"
                         for p, (now, want) in result.differing.items())
        where = f"; its evaluation differs at {len(result.table_changes)} cell(s): " + "; ".join(result.table_changes) \
            if result.table_changes else ""
        print(f"  {run.label:<40} {result.state}{detail}{where}")
        bad += not result.ok
    if STOP.is_set():
        print(f"{grid.name}: rebuild stopped by SIGTERM; run it again to go on", file=sys.stderr)
        return 128 + signal.SIGTERM
    print(f"{grid.name}: {len(runs) - bad} of {len(runs)} run(s) hold the models the ledger recorded")
    return 1 if bad else 0


def _states(grid) -> list[str]:
    from drivesim.experiments.runner import plan, run_state

    return [run_state(grid, r) for r in plan(grid)]


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    p = program_parser("drivesim-experiment", __doc__)
    p.add_argument("action", choices=["run", "status", "report", "rebuild"])
    p.add_argument("grid", help="a grid YAML or the name of a shipped one")
    p.add_argument("--backend", choices=["local", "ray"], default="local")
    p.add_argument("--address", default=None, help="Ray cluster address (e.g. auto); default: a local Ray")
    p.add_argument("--workers", type=int, default=None, help="runs at once on the local backend (default: the grid's)")
    p.add_argument("--out", type=Path, default=None,
                   help="report: output folder for <grid name>.md, .csv, ... (default docs/results)")
    p.add_argument("--allow-dirty", action="store_true",
                   help="run: on a tree with uncommitted changes (the diff's hash is recorded, the report says so)")
    p.add_argument("--allow-other-code", action="store_true",
                   help="run: on other code than the grid is pinned to (the report flags those runs)")
    p.add_argument("--at-pin", action="store_true",
                   help="run, rebuild: the steps run the code of the grid's pinned commit (a worktree under runs/code/), "
                        "so a grid goes on from a later checkout; its run directories and ledger stay here")
    p.add_argument("--runs", nargs="+", default=None, metavar="VARIANT/SEEDK",
                   help="rebuild: these runs only (default: every run the ledger holds)")
    args = p.parse_args(argv)
    from drivesim.experiments.config import load_grid

    try:
        grid = load_grid(args.grid)
        if args.workers is not None:
            if args.workers < 1:
                raise ValueError(f"--workers: must be >= 1, got {args.workers}")
            grid.workers = args.workers
        absent = _absent_model(grid) if args.action == "run" else None
        if absent:
            raise ValueError(absent)
    except ValueError as e:
        print(f"drivesim-experiment: error: {e}", file=sys.stderr)
        return 2
    if args.action == "status":
        return _status(grid)
    if args.action == "rebuild":
        return _rebuild(grid, args)
    if args.action == "report":
        from drivesim.experiments.report import write_report

        stem = (args.out or Path("docs/results")) / grid.name
        path = write_report(grid, stem, "drivesim-experiment " + " ".join(shlex.quote(a) for a in argv))
        print(f"report: {path} (rows: {stem.with_suffix('.csv')})")
        from drivesim.experiments.report_headline import quote_in_readme

        if args.out is None and Path("README.md").is_file() and quote_in_readme(Path("README.md"), grid.name, path):
            print("README.md: its headline quote updated")
        return 0
    from drivesim.experiments.provenance import ProvenanceError, code_state, pin
    from drivesim.experiments.runner import STOP, LocalBackend, RayBackend, output_dirs, run_grid, stop
    from drivesim.cli.run_lock import lock_or_exit

    lock_or_exit("drivesim-experiment", grid.grid_dir)  # one grid process per grid at a time
    code_dir = None
    try:
        if any(s in ("left", "failed") for s in _states(grid)):  # the pin is checked before any work
            if args.at_pin:  # the pinned commit's code and, for a shipped grid, its grid file
                code_dir, grid = _pinned_grid(grid, args.grid)
            pin(grid.results_dir, code_state(output_dirs(grid), code_dir), args.allow_dirty, args.allow_other_code)
        backend = RayBackend(args.address) if args.backend == "ray" else LocalBackend(grid.workers)
    except RuntimeError as e:
        print(f"drivesim-experiment: error: {e}", file=sys.stderr)
        return 2
    signal.signal(signal.SIGTERM, lambda signum, frame: stop(signum))  # pass it on to the running steps
    try:
        states = run_grid(grid, backend, allow_dirty=args.allow_dirty, allow_other_code=args.allow_other_code,
                          code_dir=code_dir)
    except ProvenanceError as e:
        print(f"drivesim-experiment: error: {e}", file=sys.stderr)
        return 2
    except RuntimeError as e:
        print(f"drivesim-experiment: error: {e}", file=sys.stderr)
        return 1
    if STOP.is_set():
        print(f"{grid.name}: stopped by SIGTERM ({sum(s == 'done' for s in states.values())} of {len(states)} runs "
              "done); run it again to go on", file=sys.stderr)
        return 128 + signal.SIGTERM
    failed = [r for r, s in states.items() if s == "failed"]
    for run in failed:
        print(f"drivesim-experiment: {run.label} failed; see {run.run_dir}/failed.json", file=sys.stderr)
    print(f"{grid.name}: {sum(s == 'done' for s in states.values())} of {len(states)} runs done")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
