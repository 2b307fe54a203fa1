"""``drivesim-render routes``: each start's route as text: its length and the junctions it crosses
with the high-level command there (CARLA's follow / left / straight / right) and where along the
route it lies, as a fraction of its length (what a route completion at a failure compares with).

    drivesim-render routes                         # Towns 1-4, Markdown
    drivesim-render routes --towns Town01 random:7 --csv routes.csv
"""
from __future__ import annotations

import csv
import sys
from pathlib import Path
from typing import Sequence

from scenes.route_summary import route_rows
from drivesim.cli.program import program_parser


def markdown(rows: Sequence[dict]) -> str:
    lines = ["| town | start | length (m) | junctions (command @ fraction of the route) | first left turn at |",
             "|---|---|---|---|---|"]
    for r in rows:
        left = "–" if r["first_left"] is None else f"{r['first_left']:.2f}"
        lines.append(f"| {r['town']} | {r['start']} | {r['length_m']:.0f} | {r['junctions'] or '–'} | {left} |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    p = program_parser("drivesim-render routes", __doc__)
    p.add_argument("--towns", nargs="+", default=["Town01", "Town02", "Town03", "Town04"])
    p.add_argument("--csv", type=Path, metavar="FILE", help="also write the rows as CSV")
    args = p.parse_args(argv)
    try:
        rows = route_rows(args.towns)
    except (ValueError, OSError) as e:
        print(f"drivesim-render routes: error: towns: {e}", file=sys.stderr)
        return 2
    print(markdown(rows))
    if args.csv:
        args.csv.parent.mkdir(parents=True, exist_ok=True)
        with open(args.csv, "w", newline="") as f:
            w = csv.DictWriter(f, list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    return 0
