"""drivesim-eval: policies × towns × start points -> the paper's table layout, as Markdown and CSV.

    drivesim-eval --policy expert random runs/lanekeep_cpu/checkpoints/model_00002000.pt \\
        --towns Town01 Town02 --starts 1 2 3 4 --out runs/eval/lanekeep --video
    drivesim-eval --suite test --policy expert random --workers 2 --out runs/suite/test

``--suite NAME`` drives a benchmark suite's fixed routes instead (``drivesim/suites``: ``test``
to report results, ``dev`` to choose models) and writes the leaderboard's figures; it resumes.
``drivesim-eval select --suite dev --policy A B ...`` chooses among models on a dev suite and
records what the choice read (``selection.json``); ``drivesim-eval curve RUN ...`` drives a
training run's checkpoints on towns it never saw: its held-out learning curve; ``drivesim-eval
pair BASE CANDIDATE`` pairs two suite evaluations episode by episode; ``drivesim-eval probe
BC.pt --data ...`` reads a BC model's errors on expert frames by situation.

A policy is ``expert`` (the scripted driver), ``random``, a checkpoint file, or a run directory
(its newest checkpoint); ``name=spec`` sets the row label. Tables: cell = maximum episode reward
(paper Tables 7-8), then mean route completion, collision-free rate and driving score per cell.
"""
from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from drivesim.cli.output_paths import require_writable
from drivesim.cli.program import dispatch, lazy_main, program_parser, start_or_random

#: where the tables go when --out is not given: under the git-ignored runs/
DEFAULT_OUT = "runs/eval"
#: the tables' file stem inside --out: <out>/eval.md and <out>/eval.csv
TABLE_STEM = "eval"


#: sub-command -> (what it does, its main)
SUBCOMMANDS = {"select": ("choose among models on a dev suite, recording what the choice read",
                          lazy_main("drivesim.cli.select_model")),
               "curve": ("a run's held-out learning curve: its checkpoints driven on unseen towns",
                         lazy_main("drivesim.cli.eval_curve")),
               "pair": ("two suite evaluations paired episode by episode: a pilot against its baseline",
                        lazy_main("drivesim.cli.eval_pair")),
               "probe": ("a BC model's offline errors on datasets' expert frames, by situation",
                         lazy_main("drivesim.cli.eval_probe"))}


def main(argv: list[str] | None = None) -> int:
    return dispatch("drivesim-eval", __doc__, sys.argv[1:] if argv is None else argv, SUBCOMMANDS, _evaluate)


def _evaluate(argv: list[str]) -> int:
    p = program_parser("drivesim-eval", __doc__, {name: line for name, (line, _) in SUBCOMMANDS.items()},
                       usage="drivesim-eval [select|curve|pair|probe] [options]")
    p.add_argument("--policy", nargs="+", default=["expert", "random"],
                   help="expert, random, a checkpoint file or run dir, a BC file (bc.pt); label=spec to name a row")
    p.add_argument("--env-id", default="DriveSim-LaneKeep-v0")
    p.add_argument("--towns", nargs="+", default=["Town01", "Town02"])
    p.add_argument("--starts", nargs="+", type=start_or_random, default=[1, 2, 3, 4])
    p.add_argument("--episodes", type=int, default=1, help="episodes per cell (seeds seed..seed+n-1)")
    p.add_argument("--seed", type=int, default=0,
                   help="traffic seed of each cell's first episode (the n episodes take seed..seed+n-1)")
    p.add_argument("--max-episode-steps", type=int, default=None)
    p.add_argument("--traffic-density", type=float, default=None)
    p.add_argument("--device", default="cpu")
    p.add_argument("--workers", type=int, default=1, help="cells run in this many processes (one core each)")
    p.add_argument("--out", default=None,
                   help=f"output folder: eval.md, eval.csv and videos/ (a suite: report.md, ...; default "
                   f"{DEFAULT_OUT}, a suite runs/suite/<suite>)")
    p.add_argument("--video", action="store_true", help="MP4 of the first episode of each cell (chase camera)")
    p.add_argument("--video-policy", action="append", metavar="LABEL",
                   help="with --video: record only this policy (repeatable; default: all)")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--suite", help="a benchmark suite (shipped name or YAML): its routes replace the grid")
    p.add_argument("--routes", nargs="+", help="with --suite: only these route ids (a smoke run; reported partial)")
    p.add_argument("--allow-seen", action="store_true",
                   help="with --suite test: run a policy trained on some of its towns or weathers (reported so)")
    p.add_argument("--blind", nargs="+", metavar="SENSOR", default=[],
                   help="also drive each learned policy with each SENSOR (rgb, depth, lidar, ...) held at its "
                        "first frame of the episode: a row LABEL-blind-SENSOR each")
    args = p.parse_args(argv)
    given = [a.split("=", 1)[0] for a in argv if a.startswith("--")]
    if args.routes and not args.suite:
        p.error("--routes needs --suite")
    for flag, value in (("--episodes", args.episodes), ("--workers", args.workers),
                        ("--max-episode-steps", args.max_episode_steps)):
        if value is not None and value < 1:
            p.error(f"{flag} must be >= 1")
    if args.video_policy and not args.video:
        p.error("--video-policy needs --video")
    if args.blind:
        from policies.blinding import blinded_items
        from policies.evaluation import BASELINES, policy_label

        args.policy = blinded_items(args.policy, args.blind, policy_label, BASELINES)
    if args.out is None:
        args.out = f"runs/suite/{Path(args.suite).stem}" if args.suite else DEFAULT_OUT
    require_writable("drivesim-eval", "--out", Path(args.out))
    if args.suite:
        from drivesim.cli import eval_suite

        return eval_suite.run(args, given)
    import torch

    import drivesim  # noqa: F401  (registers the envs)
    from drivesim.evaluation import evaluate_policies, write_tables
    from drivesim.evaluation.rollout import EvaluationInterrupted, check_env_id, check_grid
    from policies.evaluation import policy_label, resolve_policy
    from policies.rl.checkpoint import CheckpointError

    torch.set_num_threads(1)
    labelled = [policy_label(item) for item in args.policy]
    if len({label for label, _ in labelled}) < len(labelled):
        p.error(f"--policy: two policies share a label ({', '.join(label for label, _ in labelled)}); name them label=spec")
    env_kwargs: dict[str, Any] = {}
    if args.max_episode_steps:
        env_kwargs["max_episode_steps"] = args.max_episode_steps
    if args.traffic_density is not None:
        env_kwargs["traffic_density"] = args.traffic_density
    out = Path(args.out)
    tables = out / TABLE_STEM
    try:
        check_env_id(args.env_id)
        check_grid(args.towns, args.starts)
        policies = {label: resolve_policy(spec, args.device, args.seed) for label, spec in labelled}
        for label, resolved in policies.items():
            print(f"policy {label}: {resolved.source}", flush=True)  # which file (and iteration) runs
        results = evaluate_policies(policies, args.env_id, args.towns, args.starts, args.episodes, env_kwargs,
                                    args.seed, out / "videos" if args.video else None,
                                    show_progress=not args.no_progress, workers=args.workers,
                                    video_policies=args.video_policy)
    except (ValueError, CheckpointError) as e:
        print(f"drivesim-eval: error: {e}", file=sys.stderr)
        return 2
    except EvaluationInterrupted as stop:
        if stop.results:
            md, path_csv = write_tables(stop.results, args.towns, args.starts, tables)
            print(f"\ninterrupted: tables of the finished episodes: {md}, {path_csv}", file=sys.stderr)
        else:
            print("\ninterrupted before any episode finished: no tables written", file=sys.stderr)
        return 130
    md, path_csv = write_tables(results, args.towns, args.starts, tables)
    print(md.read_text())
    print(f"tables: {md}, {path_csv}" + (f"\nvideos: {out / 'videos'}" if args.video else ""))
    expected = len(args.towns) * len(args.starts) * args.episodes
    incomplete = [label for label in policies if len(results.get(label, [])) < expected]
    if incomplete:  # a policy that broke mid-way: its rows are partial (the error is above)
        print(f"drivesim-eval: incomplete: {', '.join(incomplete)} did not finish every episode", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
