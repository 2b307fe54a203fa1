"""Tabulate a policy over training seeds from drivesim-eval's cell CSVs: a per-seed table, then
mean ± std and the worst seed per town.

    python -m drivesim.cli.seed_table runs/eval_s0.csv runs/eval_s1.csv runs/eval_s2.csv \\
        --policy sac --group "SAC from BC" --out docs/results --name lanekeep_sac_seeds

Each file is one training seed's evaluation (``drivesim-eval --out DIR`` writes ``DIR/eval.csv``);
``--policy`` keeps only those labels of each file, ``--group`` names the runs together (default:
each run's label). Prints Markdown; ``--out DIR`` also writes ``DIR/NAME.md``, ``NAME_runs.csv`` and
``NAME_summary.csv``.
"""
from __future__ import annotations

import sys
from pathlib import Path
from drivesim.cli.program import program_parser


def main(argv: list[str] | None = None) -> int:
    p = program_parser("python -m drivesim.cli.seed_table", __doc__)
    p.add_argument("files", nargs="+", type=Path, help="drivesim-eval cell CSVs, one per training seed")
    p.add_argument("--policy", nargs="+", help="keep only these policy labels (default: all)")
    p.add_argument("--group", help="one name for all the runs (default: each run's policy label)")
    p.add_argument("--out", type=Path, help="output folder for NAME.md, NAME_runs.csv and NAME_summary.csv")
    p.add_argument("--name", default="seed_table", help="the files' name in --out (default seed_table)")
    args = p.parse_args(argv)
    from drivesim.evaluation.seeds import across_runs, per_run, read_runs, seed_tables_markdown

    try:
        for f in args.files:
            if not f.is_file():
                raise ValueError(f"{f}: no such file")
        runs = per_run(read_runs(args.files, args.group, args.policy))
    except (ValueError, OSError) as e:
        print(f"seed_table: error: {e}", file=sys.stderr)
        return 2
    summary = across_runs(runs)
    text = seed_tables_markdown(runs, summary)
    print(text, end="")
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / f"{args.name}.md").write_text(text)
        runs.to_csv(args.out / f"{args.name}_runs.csv", index=False)
        summary.to_csv(args.out / f"{args.name}_summary.csv", index=False)
    return 0


if __name__ == "__main__":
    sys.exit(main())
