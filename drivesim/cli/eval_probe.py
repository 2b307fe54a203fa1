"""drivesim-eval probe: a BC model's offline errors on the expert frames of datasets, by situation
(straight road, bends, hard steering, junction turns), to see what it misreads in unseen towns.

    drivesim-eval probe runs/bc/bc.pt --own-val --data valtowns=data/val_towns8 --out runs/probe/bc

``--own-val`` adds the model's own validation episodes (of its training towns, listed in the
``pretrain.yaml`` beside the BC file); ``--data LABEL=DIR`` adds datasets, e.g. one recorded with
``purpose=validation`` in validation-split towns. Prints, and with ``--out`` writes ``probe.md``
and ``probe.json``: per dataset and situation the frames, the steering error, the ratio of
predicted to expert steering, and the perception heads' errors with the curvature ratio; then
(``state_reliance.md`` / ``.json``) how much the action moves when each entry of the state vector
is shuffled across frames (:mod:`policies.pretrain.state_reliance`): a model that reads its own
acceleration back to set its pedal shows it there.
"""
from __future__ import annotations

import sys
from pathlib import Path

from drivesim.cli.output_paths import print_and_write, require_writable
from drivesim.cli.program import program_parser

PROG = "drivesim-eval probe"


def main(argv: list[str] | None = None) -> int:
    p = program_parser(PROG, __doc__)
    p.add_argument("model", type=Path, help="a BC file (bc.pt)")
    p.add_argument("--data", nargs="+", default=[], metavar="LABEL=DIR", help="datasets to probe on, labelled")
    p.add_argument("--own-val", action="store_true", help="also the model's own validation episodes")
    p.add_argument("--out", type=Path, help="folder for probe.md and probe.json")
    p.add_argument("--threads", type=int, default=1)
    args = p.parse_args(argv)
    if not args.data and not args.own_val:
        p.error("give --data LABEL=DIR, --own-val, or both")
    if args.out is not None:
        require_writable(PROG, "--out", args.out)
    import yaml

    from drivesim.dataset import ShardError
    from policies.pretrain.driving import select_episodes
    from policies.pretrain.driving_model import load_bc_model
    from policies.rl.bc_file import BCFileError

    try:
        model, payload = load_bc_model(args.model)
        sets: dict[str, list[Path]] = {}
        if args.own_val:
            made = args.model.parent / "pretrain.yaml"
            if not made.is_file():
                raise ValueError(f"--own-val: no pretrain.yaml beside {args.model}")
            sets["own validation episodes"] = [Path(e) for e in yaml.safe_load(made.read_text())["val_episodes"]]
        for item in args.data:
            label, sep, folder = item.partition("=")
            if not sep or not label or not folder:
                raise ValueError(f"--data: {item!r} is not LABEL=DIR")
            sets[label] = select_episodes(folder)
        empty = [label for label, paths in sets.items() if not paths]
        if empty:
            raise ValueError(f"--data: no episodes for {empty[0]!r}")
    except (ValueError, BCFileError, ShardError, OSError) as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return 2
    import torch

    from policies.pretrain.driving import DrivingDataset
    from policies.pretrain import state_reliance
    from policies.pretrain.probe import markdown, probe

    torch.set_num_threads(args.threads)
    layout = payload.get("state_layout") or None
    results, reliance = {}, {}
    for label, paths in sets.items():
        ds = DrivingDataset(paths, state_layout=layout)
        results[label] = probe(model, ds)
        reliance[label] = state_reliance.state_reliance(model, ds, layout or ds.metas[0].get("state_layout", []))
    print_and_write(f"# Probe of `{args.model}`\n\n" + markdown(results), results, args.out, "probe")
    print_and_write(f"# What the action of `{args.model}` reads from its state\n\n" + state_reliance.markdown(reliance),
                    reliance, args.out, "state_reliance")
    return 0
