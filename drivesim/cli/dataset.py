"""drivesim-render dataset: record noise-injected expert episodes with the env's sensors.

    drivesim-render dataset --out data/lanekeep_town01                      # the defaults
    drivesim-render dataset "towns=[Town01,Town02]" "seeds=[0,1,2]" --out data/lk --workers 2
    drivesim-render dataset my_dataset.yaml noise.probability=0.05 --out data/lk
    drivesim-render dataset navigate_diverse random_towns=4 --out data/nav  # a shipped config
    drivesim-render dataset navigate_diverse --out /shared/nav --backend ray --address auto
    drivesim-render dataset driver.policy=runs/bc/bc.pt driver.expert_probability=0.3 "seeds=[2,3]" --out data/lk_dagger1
    drivesim-render dataset driver.policy=runs/bc/bc.pt driver.mixing=takeover driver.expert_probability=0 \
        driver.takeover.lateral_m=1.0 "seeds=[2,3]" --out data/lk_takeover1

With ``driver.policy`` (a ``bc.pt`` or a SAC checkpoint / run directory) that policy drives,
mixed per step with the expert (or, ``driver.mixing=takeover``, until it strays from the lane,
speeds past the expert's target or stalls, when the expert takes over for
``driver.takeover.hold_steps``), and the expert labels every frame (DAgger): train the next BC
on the old and the new folders together (``drivesim-pretrain --data A B``).

Tasks × towns × starts × seeds episodes, one HDF5 shard each under ``<out>/episodes/``, with
``dataset.yaml`` (the resolved config) and ``card.md`` / ``card.json`` beside them. Run it again
with the same arguments to continue an interrupted collection: finished episodes are skipped.
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import yaml

from drivesim.cli.output_paths import require_writable
from drivesim.cli.run_lock import lock_or_exit
from drivesim.cli.program import program_parser


SHIPPED = Path(__file__).resolve().parent.parent / "dataset" / "configs"


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = program_parser("drivesim-render dataset", __doc__)
    p.add_argument("items", nargs="*", metavar="CONFIG.yaml | key=value",
                   help="an optional YAML file, then dotted overrides (values parsed as YAML)")
    p.add_argument("--out", required=True, help="dataset folder (created; an existing one is continued)")
    p.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1),
                   help="processes, each collecting a (task, town, start) cell at one traffic density at a time "
                        "(default: min(2, cores))")
    p.add_argument("--backend", choices=("local", "ray"), default="local",
                   help="local processes, or each cell a Ray task (the --out folder must be shared)")
    p.add_argument("--address", help="with --backend ray: the cluster (e.g. auto); default: a local Ray")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--print-config", action="store_true", help="print the resolved config and exit")
    args = p.parse_intermixed_args(argv)
    if args.workers < 1:
        p.error("--workers must be >= 1")
    if args.address and args.backend != "ray":
        p.error("--address needs --backend ray")
    return args


def load_config(items: list[str]):  # -> DatasetConfig
    """Defaults <- the YAML file (if the first item is one) <- dotted overrides."""
    from drivesim.dataset import dataset_config
    from scenes.configtools import config_error, deep_update, parse_overrides

    data: dict = {}
    if items and "=" not in items[0]:
        path = Path(items[0])
        if not path.is_file() and path.suffix == "" and (SHIPPED / f"{items[0]}.yaml").is_file():
            path = SHIPPED / f"{items[0]}.yaml"  # a shipped config by name
        if not path.is_file():
            known = ", ".join(sorted(p.stem for p in SHIPPED.glob("*.yaml")))
            raise config_error(items[0], f"no such config file or shipped config ({known}); overrides look like "
                                         "key=value")
        data = yaml.safe_load(path.read_text()) or {}
        if not isinstance(data, dict):
            raise config_error(items[0], "the config file must hold a mapping")
        items = items[1:]
    return dataset_config(deep_update(data, parse_overrides(items)))


def main(argv: list[str] | None = None) -> int:
    from policies.rl.bc_file import BCFileError
    from policies.rl.checkpoint import CheckpointError

    args = parse_args(argv)
    require_writable("drivesim-render dataset", "--out", args.out)
    try:
        cfg = load_config(args.items)
        if args.print_config:
            from scenes.configtools import to_plain

            print(yaml.safe_dump(to_plain(cfg), sort_keys=False), end="")
            return 0
        from drivesim.dataset.collect import prepare_root

        driver_loader = None
        if cfg.driver.policy:
            from functools import partial

            from policies.evaluation import driver_policy

            driver_policy(cfg.driver.policy, cfg.sensors)  # refused here, before any scene is built
            driver_loader = partial(driver_policy, sensors=cfg.sensors)
        lock_or_exit("drivesim-render dataset", args.out)  # one collection per folder at a time
        prepare_root(args.out, cfg)
    except (ValueError, OSError, CheckpointError, BCFileError) as e:  # a refused driver file too
        print(f"drivesim-render dataset: error: {e}", file=sys.stderr)
        return 2
    from drivesim.dataset import collect

    try:
        card = collect(args.out, cfg, workers=args.workers, show_progress=not args.no_progress,
                       driver_loader=driver_loader, backend=args.backend, address=args.address)
    except OSError as e:  # a full disk: finished shards are whole, the one being written is not kept
        print(f"drivesim-render dataset: error: cannot write to {args.out}: {e.strerror or e}; the finished "
              "episodes are kept: run the same command again to go on", file=sys.stderr)
        return 1
    print((Path(args.out) / "card.md").read_text(), end="")
    print(f"\n{card['episodes']} episodes, {card['frames']} frames in {os.path.abspath(args.out)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
