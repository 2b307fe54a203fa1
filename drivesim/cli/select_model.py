"""drivesim-eval select: choose a model on a dev suite, recording what the choice read.

    drivesim-eval select --suite dev --policy a=runs/bc_a/bc.pt b=runs/bc_b/bc.pt --out runs/select/bc

Drives every candidate on the suite (resumably, as ``drivesim-eval --suite``), picks the one with
the highest mean driving score (ties: route completion, then the order given) and writes
``selection.json``: the suite it read (name, version, SHA-256), each candidate's file, digest and
scores, the choice. A ``purpose: test`` suite is refused: a test suite is read only to report.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any
from drivesim.cli.program import program_parser


def choose(scores: dict[str, dict[str, float]]) -> str:
    """The label with the best (driving score, route completion); the first given on a tie."""
    order = list(scores)
    return max(order, key=lambda k: (scores[k]["driving_score"], scores[k]["route_completion"], -order.index(k)))


def main(argv: list[str] | None = None) -> int:
    p = program_parser("drivesim-eval select", __doc__)
    p.add_argument("--suite", default="dev", help="a dev suite (shipped name or YAML)")
    p.add_argument("--policy", nargs="+", required=True, help="candidates: label=spec or spec")
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--device", default="cpu")
    p.add_argument("--out", required=True, help="folder: the episodes, the report and selection.json")
    args = p.parse_args(argv)
    if args.workers < 1:
        p.error("--workers must be >= 1")
    from drivesim.evaluation.suite import load_suite

    try:
        suite = load_suite(args.suite)
    except ValueError as e:
        print(f"drivesim-eval select: error: {e}", file=sys.stderr)
        return 2
    if suite.purpose != "dev":
        print(f"drivesim-eval select: error: --suite {suite.label} is a {suite.purpose} suite: models are chosen on a dev "
              "suite, and a test suite is read only to report", file=sys.stderr)
        return 2
    from drivesim.cli import eval_suite

    run_args = argparse.Namespace(suite=args.suite, policy=args.policy, workers=args.workers, device=args.device,
                                  out=args.out, routes=None, allow_seen=False, no_progress=True)
    code = eval_suite.run(run_args, [])
    if code != 0:
        return code
    summary = json.loads((Path(args.out) / "summary.json").read_text())
    run = json.loads((Path(args.out) / "run.json").read_text())
    scores = {label: {k: p["total"][k] for k in ("driving_score", "route_completion", "infraction_penalty")}
              for label, p in summary["policies"].items()}
    chosen = choose(scores)
    record: dict[str, Any] = {"read": [{"suite": suite.name, "version": suite.version, "purpose": suite.purpose,
                                        "sha256": suite.sha256}],
                              "candidates": {label: {**run["policies"][label], **scores[label]} for label in scores},
                              "chosen": chosen, "chosen_source": run["policies"][chosen]["source"]}
    (Path(args.out) / "selection.json").write_text(json.dumps(record, indent=1))
    print(f"chosen on {suite.label}: {chosen} ({run['policies'][chosen]['source']}), driving score "
          f"{scores[chosen]['driving_score']:.3f}; recorded in {Path(args.out) / 'selection.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
