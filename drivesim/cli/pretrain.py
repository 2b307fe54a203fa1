"""drivesim-pretrain: pre-train one fusion encoder as a classifier (paper section 4.2).

Examples:
  drivesim-pretrain --dataset drivesim --data data/lk --out runs/bc   # the whole model, by BC (see -h there)
  drivesim-pretrain --encoder pointnet2 --dataset synthetic --epochs 5 --out runs/pre/lidar
  drivesim-pretrain --encoder vit --dataset cifar100 --data ~/data/cifar-100-python --config paper
  drivesim-pretrain --encoder pointnet2 --dataset modelnet40 --data ~/data/modelnet40_ply_hdf5_2048

Writes <out>/metrics.csv (per epoch: loss, Top-1, overall and mean per-class accuracy) and
<out>/<modality>_<encoder>.pt, which FusionModel loads by modality name
(``model.load_encoder_weights(path)`` or the config key ``<encoder>.weights``).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Sequence

import torch

from policies.configs import ENCODER_FOR, NAMED_CONFIGS, get_config, parse_overrides
from policies.encoders import build_encoder
from policies.pretrain.datasets import DATASET_MODALITIES, load_dataset
from policies.pretrain.train import TrainConfig, train_encoder
from drivesim.cli.output_paths import require_writable
from drivesim.cli.program import program_parser

MODALITY_OF = {enc: m for m, enc in ENCODER_FOR.items()}


def build_parser() -> argparse.ArgumentParser:
    p = program_parser("drivesim-pretrain", __doc__)
    p.add_argument("--encoder", choices=sorted(MODALITY_OF),
                   help="vit (RGB), densenet (depth) or pointnet2 (LiDAR); required unless --dataset drivesim")
    p.add_argument("--dataset", default="synthetic", choices=sorted([*DATASET_MODALITIES, "drivesim"]),
                   help="synthetic needs no files; cifar100 / modelnet40 read --data (default synthetic); "
                   "drivesim: the whole fusion model on an expert dataset (drivesim-pretrain --dataset drivesim -h)")
    p.add_argument("--data", help="local dataset folder (nothing is downloaded)")
    p.add_argument("--config", default="cpu", choices=sorted(NAMED_CONFIGS),
                   help="named model config giving the encoder's sizes (default cpu)")
    p.add_argument("overrides", nargs="*", metavar="KEY=VALUE",
                   help="override a value of the encoder's config, dotted (e.g. vit.depth=4)")
    p.add_argument("--epochs", type=int, default=10)
    p.add_argument("--batch-size", type=int, default=32)
    p.add_argument("--lr", type=float, default=1e-3)
    p.add_argument("--optimizer", default="adamw", choices=["adamw", "adam", "sgd"],
                   help="the paper uses sgd with lr 1e-4 (default adamw)")
    p.add_argument("--weight-decay", type=float, default=0.01)
    p.add_argument("--target-acc", type=float, help="stop once test Top-1 reaches this")
    p.add_argument("--num-train", type=int, default=3000, help="synthetic: training samples (default 3000)")
    p.add_argument("--num-test", type=int, default=500, help="synthetic: test samples (default 500)")
    p.add_argument("--image-size", type=int,
                   help="synthetic: rendered image size (default: the encoder's image_size)")
    p.add_argument("--limit", type=int, help="use at most this many training samples (quick runs)")
    p.add_argument("--threads", type=int, default=2, help="torch intra-op threads (default 2)")
    p.add_argument("--seed", type=int, default=0, help="training seed (initialisation and batch order)")
    p.add_argument("--out", type=Path, default=Path("runs/pretrain"), help="output folder (default runs/pretrain)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def _drivesim_dataset(argv: list[str]) -> bool:
    return "--dataset=drivesim" in argv or any(a == "--dataset" and b == "drivesim" for a, b in zip(argv, argv[1:]))


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if _drivesim_dataset(argv):
        from drivesim.cli import pretrain_driving  # the whole fusion model on an expert dataset

        return pretrain_driving.main(argv)
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.encoder is None:
        parser.error("--encoder is required (or --dataset drivesim: behaviour cloning of the whole model)")
    require_writable("drivesim-pretrain", "--out", args.out)
    torch.set_num_threads(args.threads)
    modality = MODALITY_OF[args.encoder]
    try:
        cfg = get_config(args.config, parse_overrides(args.overrides))
        enc_cfg = cfg.encoder(modality)
        if enc_cfg is None:
            raise ValueError(f"{args.encoder}: config {args.config!r} has no {args.encoder} section")
        train_cfg = TrainConfig(epochs=args.epochs, batch_size=args.batch_size, lr=args.lr,
                                optimizer=args.optimizer, weight_decay=args.weight_decay,
                                target_acc=args.target_acc, seed=args.seed, progress=not args.no_progress)
        train, test = load_dataset(
            args.dataset, modality, args.data,
            image_size=args.image_size or getattr(enc_cfg, "image_size", 32),
            num_points=getattr(enc_cfg, "num_points", 1024),
            num_train=args.num_train, num_test=args.num_test, seed=args.seed)
    except (ValueError, FileNotFoundError) as e:
        print(f"drivesim-pretrain: error: {e}", file=sys.stderr)
        return 2
    if args.limit:
        train.inputs, train.labels = train.inputs[:args.limit], train.labels[:args.limit]
    print(f"{args.encoder} ({modality}) on {args.dataset}: {len(train)} train / {len(test)} test, "
          f"{train.num_classes} classes; config {args.config}")
    encoder = build_encoder(modality, enc_cfg)
    result = train_encoder(encoder, train, test, train_cfg, args.out)
    final = result["final"]
    summary = {"encoder": args.encoder, "dataset": args.dataset, "epochs_run": final["epoch"],
               "test_top1": final["test_top1"], "test_overall_acc": final["test_overall_acc"],
               "test_mean_class_acc": final["test_mean_class_acc"], "seconds": final["seconds"],
               "weights": str(result["weights"])}
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2))
    print(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
