"""drivesim-pretrain --dataset drivesim: behaviour cloning of the whole fusion model on an expert
dataset (``drivesim-render dataset``), with auxiliary label heads.

    drivesim-pretrain --dataset drivesim --data data/lk --val-data data/lk_town02 --out runs/bc
    drivesim-pretrain --dataset drivesim --data data/lk bc_cpu.yaml epochs=4 policy.fusion_overrides.fusion=baseline
    drivesim-pretrain --dataset drivesim --data data/lk data/lk_dagger1 --out runs/bc_dagger1   # DAgger: aggregated

Positional items: an optional YAML file (a path or a shipped name under drivesim/cli/configs, default
``bc_cpu``), then dotted overrides of it. Trains on the episodes of ``--data`` (``--towns`` and
``--per-town`` filter them; several folders of one sensor config are aggregated, as DAgger's rounds are) less a
held-out fraction, and validates after each epoch on those held-out
episodes and on ``--val-data`` (a dataset of towns it does not train on). Writes
``<out>/metrics.csv``, ``<out>/bc.pt`` (weights for ``train.policy.pretrained`` and
``drivesim-eval --policy bc=<out>/bc.pt``) and ``<out>/pretrain.yaml``.
"""
from __future__ import annotations

import argparse
import signal
import sys
import time
from pathlib import Path
from typing import Any

import yaml

from drivesim.cli.output_paths import require_writable
from drivesim.cli.run_lock import lock_or_exit
from drivesim.cli.program import program_parser

CONFIG_DIR = Path(__file__).resolve().parent / "configs"


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = program_parser("drivesim-pretrain --dataset drivesim", __doc__)
    p.add_argument("items", nargs="*", metavar="CONFIG.yaml | key=value")
    p.add_argument("--dataset", choices=["drivesim"], default="drivesim")
    p.add_argument("--data", required=True, type=Path, nargs="+",
                   help="the expert dataset folder(s) to train on (one sensor config)")
    p.add_argument("--towns", nargs="+", help="train on these towns of --data only (default: all)")
    p.add_argument("--per-town", type=int, metavar="K",
                   help="train on the K lowest seeds of each town of --data only (a nested subset: the "
                        "towns-count points of a generalisation curve at equal episodes)")
    p.add_argument("--val-data", type=Path, help="a dataset of held-out towns, validated after every epoch")
    p.add_argument("--out", type=Path, default=Path("runs/bc"))
    p.add_argument("--threads", type=int, default=1,
                   help="torch intra-op threads (default 1: on two shared cores a second thread slows a BC update)")
    resume = p.add_mutually_exclusive_group()
    resume.add_argument("--resume", action="store_true",
                        help="go on from --out's resume point (refused where there is none)")
    resume.add_argument("--resume-or-start", action="store_true",
                        help="go on from --out's resume point, or start where there is none")
    args = p.parse_intermixed_args(argv)
    # ``--data A B epochs=4``: the greedy --data list took the config items that followed it
    taken = [d for d in args.data if not d.is_dir() and ("=" in str(d) or d.suffix == ".yaml")]
    args.data = [d for d in args.data if d not in taken]
    args.items = [str(d) for d in taken if d.suffix == ".yaml"] + args.items + [str(d) for d in taken if d.suffix != ".yaml"]
    if not args.data:
        p.error("--data: name at least one dataset folder")
    return args


def load_config(items: list[str]):  # -> BCConfig
    from policies.pretrain.driving_train import BCConfig
    from scenes.configtools import config_error, deep_update, from_dict, parse_overrides

    name = "bc_cpu"
    if items and "=" not in items[0]:
        name, items = items[0], items[1:]
    path = Path(name) if Path(name).is_file() else CONFIG_DIR / (name if name.endswith(".yaml") else f"{name}.yaml")
    if not path.is_file():
        raise config_error(name, "neither a file nor a shipped config (overrides look like key=value)")
    data = yaml.safe_load(path.read_text()) or {}
    if not isinstance(data, dict):
        raise config_error(str(path), "the config file must hold a mapping")
    return from_dict(BCConfig, deep_update(data, parse_overrides(items)))


def dataset_sensors(roots: list[Path]) -> dict:
    """The sensor config the dataset folders share (from their ``dataset.yaml``); folders recorded
    with different sensors are refused, naming the folder. Folders that differ only in the
    state's ego entries aggregate (the model's state is selected by name from each)."""
    from drivesim.sensors.suite import SensorSuiteConfig

    configs = []
    for root in roots:
        saved = root / "dataset.yaml"
        configs.append((yaml.safe_load(saved.read_text()) or {}).get("sensors", {}) if saved.is_file() else {})
    first = SensorSuiteConfig.from_dict(configs[0])
    for root, sensors in zip(roots[1:], configs[1:]):  # defaults filled in, as the DAgger driver's are
        if any(key != "state.ego" for key, _, _ in first.differences(SensorSuiteConfig.from_dict(sensors))):
            raise ValueError(f"--data: {root} was recorded with other sensors than {roots[0]}")
    return configs[0]


def model_sensors(recorded: dict, overrides: dict) -> dict:
    """The model's sensor config: the datasets' with ``sensors`` (the BC config's overrides)
    applied. Only the state may change, as the images cannot be re-rendered: another change is
    refused, naming the sensor."""
    from drivesim.sensors.suite import SensorSuiteConfig
    from scenes.configtools import config_error, deep_update

    model = deep_update(recorded, overrides)
    for key, _, _ in SensorSuiteConfig.from_dict(model).differences(SensorSuiteConfig.from_dict(recorded)):
        if not key.startswith("state."):
            raise config_error(f"sensors.{key.split('.')[0]}",
                               "differs from the datasets' (only sensors.state may change)")
    return model


def check_splits(train_paths: list[Path], val_paths: list[Path]) -> None:
    """ValueError naming the first episode of a town a BC model must not read: a test-split town
    anywhere, a validation-split town among the training episodes (it may only be validated on)."""
    from drivesim.dataset import read_meta
    from scenes.presets import town_split

    for flag, paths, refused in (("--data", train_paths, ("test", "val")), ("--val-data", val_paths, ("test",))):
        for path in paths:
            split = town_split(str(read_meta(path)["town"]))
            if split in refused:
                use = "it may only be validated on (--val-data)" if split == "val" else "it is read only to report"
                raise ValueError(f"{flag}: {path} is an episode of a {split}-split town; {use}")


def check_labels(paths: list[Path], names: tuple[str, ...]) -> None:
    """ValueError naming the first episode that does not record a label the auxiliary heads need
    (one collected before the label existed)."""
    from drivesim.dataset.path_labels import PATH_LABELS
    from drivesim.dataset.shards import label_names

    for path in paths:
        missing = [k for k in names if k not in label_names(path)]
        if missing and missing[0] in PATH_LABELS:
            raise ValueError(f"aux_labels: {path} has no {missing[0]!r} (a path label: only episodes the expert "
                             "drove throughout, with speed and steering in the state, have it); leave it out")
        if missing:
            raise ValueError(f"aux_labels: {path} does not record {missing[0]!r} (collected before the label "
                             "existed); collect it again or leave the label out")


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    require_writable("drivesim-pretrain", "--out", args.out)
    from drivesim.dataset import ShardError
    from policies.pretrain.driving import first_per_town, select_episodes, split_episodes

    try:
        cfg = load_config(args.items)

        sensors = model_sensors(dataset_sensors(args.data), cfg.sensors)
        if not cfg.allow_other_driver:
            from policies.pretrain.dagger_check import check_dagger_drivers
            from scenes.configtools import to_plain

            check_dagger_drivers(list(args.data), to_plain(cfg.policy), cfg.pedal)
        paths = [p for root in args.data for p in select_episodes(root, towns=args.towns)]
        if args.per_town is not None:
            paths = first_per_town(paths, args.per_town)
        if not paths:
            raise ValueError(f"--data: no episodes in {' '.join(map(str, args.data))}"
                             + (f" for towns {args.towns}" if args.towns else ""))
        val_paths = select_episodes(args.val_data) if args.val_data else []
        if args.val_data and not val_paths:
            raise ValueError(f"--val-data: no episodes in {args.val_data}")
        check_splits(paths, val_paths)
        check_labels([*paths, *val_paths], cfg.heads())
    except (ValueError, ShardError, OSError) as e:
        print(f"drivesim-pretrain: error: {e}", file=sys.stderr)
        return 2
    lock_or_exit("drivesim-pretrain", args.out)  # one BC run per folder at a time
    import torch

    from drivesim.sensors.suite import SensorSuiteConfig
    from policies.pretrain import bc_resume
    from policies.pretrain.driving import DrivingDataset
    from policies.exposure import episodes_exposure
    from policies.pretrain.driving_train import BCStopped, train_bc
    from scenes.configtools import to_plain

    torch.set_num_threads(args.threads)
    train_paths, held_out = split_episodes(paths, cfg.val_fraction, cfg.seed)
    made_with = bc_resume.fingerprint(to_plain(cfg), train_paths)
    try:  # before any data is loaded
        resume_from = bc_resume.read(args.out, made_with, required=args.resume) \
            if args.resume or args.resume_or_start else None
    except bc_resume.BCResumeError as e:
        print(f"drivesim-pretrain: error: --resume: {e}", file=sys.stderr)
        return 2
    t0 = time.time()
    state = SensorSuiteConfig.from_dict(sensors).state
    layout = state.layout() if state.enabled else None
    if cfg.pedal == "target_speed" and "speed" not in (layout or []):
        print("drivesim-pretrain: error: pedal: target_speed needs the speed in the state (sensors.state.ego)",
              file=sys.stderr)
        return 2
    if cfg.stream_window:  # the sensor frames stay in the shards, a window of episodes decoded at a time
        from functools import partial

        from policies.pretrain.streaming import StreamingDrivingDataset

        Frames: Any = partial(StreamingDrivingDataset, window=cfg.stream_window)
    else:
        Frames = DrivingDataset
    try:
        train = Frames(train_paths, random_shift_pad=cfg.random_shift_pad, state_layout=layout)
        validations = {}
        if held_out:
            validations["val"] = Frames(held_out, groups=train.groups, state_layout=layout)
        if val_paths:
            validations["town"] = Frames(val_paths, groups=train.groups, state_layout=layout)
    except ShardError as e:
        print(f"drivesim-pretrain: error: {e}", file=sys.stderr)
        return 2
    print(f"BC on {len(train)} frames of {len(train_paths)} episodes; validation: "
          + ", ".join(f"{k} {len(v)} frames" for k, v in validations.items()) + f" (loaded in {time.time() - t0:.0f} s)",
          flush=True)
    run = {"config": to_plain(cfg), "data": [str(d) for d in args.data], "towns": args.towns, "per_town": args.per_town,
           "val_data": str(args.val_data or ""),
           "train_episodes": [str(p) for p in train_paths], "val_episodes": [str(p) for p in held_out]}
    (args.out / "pretrain.yaml").write_text(yaml.safe_dump(run, sort_keys=False))
    try:
        exposure = episodes_exposure(train_paths, [*held_out, *val_paths])  # towns and weathers it learnt from
        row = train_bc(train, validations, cfg, args.out, extra={"sensors": sensors, "state_layout": layout or [],
                                                                 "trained_on": exposure},
                       made_with=made_with, resume_from=resume_from)
    except BCStopped as stop:
        print(f"{stop}; resume point saved in {bc_resume.path(args.out)}; continue with --resume", flush=True)
        return 128 + int(getattr(signal, stop.signal_name))  # the shell's code for a signalled stop
    except OSError as e:  # a full disk: the previous resume point is whole (written atomically)
        print(f"drivesim-pretrain: error: cannot write to {args.out}: {e.strerror or e}; its last resume point is "
              "intact: continue with --resume", file=sys.stderr)
        return 1
    print(f"done: {row['updates']} updates in {row['seconds']:.0f} s; weights {args.out / 'bc.pt'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
