"""drivesim-eval pair: two suite evaluations paired episode by episode (same route, same traffic
seed), the way a one-change pilot is read against its baseline.

    drivesim-eval pair runs/pilots/base/eval runs/pilots/dagger/eval --out runs/pilots/dagger/pair

Each side is a ``drivesim-eval --suite`` output folder, or ``FOLDER:LABEL`` when it holds several
policies. Prints, and with ``--out`` writes ``pair.md`` and ``pair.json``: the driving score and
route completion of both over the episodes they share, the mean difference, the routes up and
down, a sign test and a sign-flip permutation test over the routes, and both sides' infractions
per km, endings and failure places. One model a side: a pilot's reading, not a recipe's claim.
"""
from __future__ import annotations

import sys
from pathlib import Path

from drivesim.cli.output_paths import print_and_write, require_writable
from drivesim.cli.program import program_parser

PROG = "drivesim-eval pair"


def main(argv: list[str] | None = None) -> int:
    p = program_parser(PROG, __doc__)
    p.add_argument("base", help="the baseline's suite evaluation folder (FOLDER or FOLDER:LABEL)")
    p.add_argument("candidate", help="the candidate's suite evaluation folder (FOLDER or FOLDER:LABEL)")
    p.add_argument("--out", type=Path, help="folder for pair.md and pair.json")
    args = p.parse_args(argv)
    from drivesim.experiments.pairing import load_side, markdown, pair

    if args.out is not None:
        require_writable(PROG, "--out", args.out)
    try:
        base, candidate = load_side(args.base), load_side(args.candidate)
        result = pair(base, candidate)
    except ValueError as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return 2
    text = markdown(base, candidate, result)
    print_and_write(text, result, args.out, "pair")
    return 0
