"""``drivesim-eval --suite NAME``: policies on a benchmark suite's fixed routes, leaderboard figures.

    drivesim-eval --suite test --policy expert random --workers 2 --out runs/suite/test

Resumable: run it again with the same ``--out`` and it drives only the episodes it has not.
Writes ``report.md``, ``summary.json`` and ``episodes.csv`` in ``--out`` (a folder).
"""
from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any


#: drivesim-eval's grid flags, which a suite fixes itself
GRID_FLAGS = ("--towns", "--starts", "--episodes", "--seed", "--env-id", "--max-episode-steps", "--traffic-density",
              "--video", "--video-policy")


def run(args: Any, given: list[str]) -> int:
    """The suite branch of drivesim-eval (``given``: the flags on the command line)."""
    clash = [flag for flag in GRID_FLAGS if flag in given]
    if clash:
        print(f"drivesim-eval: error: {clash[0]}: a suite fixes its routes, weathers and seeds; "
              "leave it out with --suite",
              file=sys.stderr)
        return 2
    import torch

    from drivesim.evaluation.suite import load_suite, verify_routes
    from drivesim.evaluation.suite_report import suite_cells, write_report
    from drivesim.evaluation.suite_run import read_episodes, run_suite, start_run
    from drivesim.experiments.provenance import code_state, code_text, path_digest
    from policies.blinding import split_blind
    from policies.evaluation import policy_label, resolve_policy
    from policies.exposure import training_exposure
    from policies.rl.checkpoint import CheckpointError

    torch.set_num_threads(1)
    out = Path(args.out)
    try:
        suite = load_suite(args.suite)
        full = len(suite.routes)
        verify_routes(suite)
        if args.routes:
            unknown = [r for r in args.routes if r not in {route.id for route in suite.routes}]
            if unknown:
                raise ValueError(f"--routes: {unknown[0]!r} is not a route of suite {suite.label}")
            suite = _subset(suite, args.routes)
        labelled = dict(policy_label(item) for item in args.policy)
        if len(labelled) < len(args.policy):
            raise ValueError("--policy: two policies share a label; name them label=spec")
        sources, seen = {}, {}
        for label, spec in labelled.items():
            resolved = resolve_policy(spec, args.device, 0)  # refuses a bad file here, before any work
            base = split_blind(spec)[0]  # a blinded row reads the same file
            digest = path_digest(Path(base)) if Path(base).exists() else None
            sources[label] = {"source": resolved.source, "sha256": digest}
            seen[label] = not_held_out(suite, training_exposure(base))
            print(f"policy {label}: {resolved.source}", flush=True)
        refused = {label: why for label, why in seen.items() if why}
        if refused and suite.purpose == "test" and not args.allow_seen:
            label, why = next(iter(refused.items()))
            raise ValueError(f"--policy {label}: {describe(why)}; a test suite reports held-out driving only "
                             "(--allow-seen runs it anyway, and the report says so)")
        start_run(out, suite, sources)
    except (ValueError, CheckpointError) as e:
        print(f"drivesim-eval: error: {e}", file=sys.stderr)
        return 2
    state = code_state(exclude=[out])
    t0 = time.time()

    def progress(done: int, total: int) -> None:
        if not args.no_progress:
            print(f"suite {suite.label}: {done}/{total} episodes ({time.time() - t0:.0f} s)", flush=True)

    try:
        run_suite(suite, labelled, out, resolve_policy, workers=args.workers, device=args.device, progress=progress)
    except KeyboardInterrupt:
        print(f"\ninterrupted: the finished episodes are kept in {out}; run again to continue", file=sys.stderr)
        return 130
    records = [r for r in read_episodes(out) if r["policy"] in labelled]
    header = [f"Suite `{suite.label}` (`{suite.path.name}`, SHA-256 `{suite.sha256[:16]}`), "
              f"{len(suite.routes)} routes × traffic seeds {list(suite.traffic_seeds)}; "
              f"held-out weathers: {', '.join(suite.held_out_weathers) or 'none'}.",
              f"Code: {code_text(state)}."]
    if args.routes:
        header.append(f"SMOKE RUN: {len(suite.routes)} of the suite's {full} routes (--routes); not a suite result.")
    for label, src in sources.items():
        digest = f" (SHA-256 `{src['sha256'][:16]}`)" if src["sha256"] else ""
        held = f"NOT HELD OUT: {describe(seen[label])}" if seen[label] else "every route held out"
        header.append(f"Policy `{label}`: {src['source']}{digest}; {held}.")
    summary = write_report(out, suite, records, list(labelled), header, seen)
    suite_cells(records).to_csv(out / "eval.csv", index=False)  # the cell table other tools read
    print((out / "report.md").read_text())
    incomplete = [label for label, p in summary["policies"].items() if not p["complete"]]
    if incomplete:
        print(f"drivesim-eval: incomplete: {', '.join(incomplete)} (run again to continue)", file=sys.stderr)
        return 1
    return 0


def not_held_out(suite: Any, exposure: dict | None) -> dict[str, list[str]]:
    """route id → why it is not held out for a policy of ``exposure`` (its town was trained or
    selected on, its held-out weather was seen, or nothing is recorded); held-out routes absent.
    A training weather seen on a route not in a held-out weather is by design, not listed."""
    from policies.exposure import seen_by

    out = {}
    for route in suite.routes:
        why = seen_by(exposure, route.town, suite.weathers[route.weather])
        if route.weather not in suite.held_out_weathers:
            why = [w for w in why if w != "weather"]
        if why:
            out[route.id] = why
    return out


def describe(seen: dict[str, list[str]]) -> str:
    """One line: which routes are not held out, and why."""
    if any("unknown" in why for why in seen.values()):
        return "its training data is not recorded (a file from before the record), so no route is known held out"
    towns = sorted({rid for rid, why in seen.items() if "town" in why})
    weathers = sorted({rid for rid, why in seen.items() if "weather" in why})
    parts = ([f"trained or selected on the towns of {len(towns)} routes ({', '.join(towns)})"] if towns else []) + \
        ([f"saw the held-out weather of {len(weathers)} routes ({', '.join(weathers)})"] if weathers else [])
    return "; ".join(parts)


def _subset(suite: Any, route_ids: list[str]) -> Any:
    """``suite`` with only ``route_ids`` (a smoke run; its report says how many routes it holds)."""
    from dataclasses import replace

    return replace(suite, routes=tuple(r for r in suite.routes if r.id in route_ids))
