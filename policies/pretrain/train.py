"""Pre-train one encoder as a classifier (paper 4.2) and save weights the fusion model loads."""
from __future__ import annotations

import csv
import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import torch
import torch.nn as nn
import torch.nn.functional as F
from tqdm import tqdm

from policies.encoders.weights import save_encoder
from policies.pretrain.datasets import Split
from policies.pretrain.metrics import classification_metrics, confusion_matrix

CSV_FIELDS = ("epoch", "train_loss", "train_acc", "test_top1", "test_overall_acc",
              "test_mean_class_acc", "lr", "seconds")


@dataclass(frozen=True)
class TrainConfig:
    """Optimisation settings. The paper uses SGD at lr 1e-4 for ~100 epochs; for short CPU
    runs AdamW with a cosine schedule converges far faster, so it is the default."""

    epochs: int = 10
    batch_size: int = 32
    lr: float = 1e-3
    optimizer: str = "adamw"  # "adamw" | "adam" | "sgd"
    momentum: float = 0.9  # sgd only
    weight_decay: float = 0.01
    eval_batch_size: int = 128
    target_acc: float | None = None  # stop after the first epoch whose test top-1 reaches it
    seed: int = 0
    progress: bool = True

    def __post_init__(self) -> None:
        for name in ("epochs", "batch_size", "eval_batch_size"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name}: must be > 0, got {getattr(self, name)!r}")
        if not (self.lr > 0 and math.isfinite(self.lr)):
            raise ValueError(f"lr: must be a positive number, got {self.lr!r}")
        if self.optimizer not in ("adamw", "adam", "sgd"):
            raise ValueError(f"optimizer: must be adamw, adam or sgd, got {self.optimizer!r}")


class EncoderClassifier(nn.Module):
    """Encoder followed by a linear classification head."""

    def __init__(self, encoder: nn.Module, num_classes: int) -> None:
        super().__init__()
        self.encoder = encoder
        self.head = nn.Linear(encoder.out_dim, num_classes)

    def forward(self, x: Any) -> torch.Tensor:
        return self.head(self.encoder(x))


def _optimizer(params: Any, cfg: TrainConfig) -> torch.optim.Optimizer:
    if cfg.optimizer == "sgd":
        return torch.optim.SGD(params, lr=cfg.lr, momentum=cfg.momentum, weight_decay=cfg.weight_decay)
    if cfg.optimizer == "adam":
        return torch.optim.Adam(params, lr=cfg.lr, weight_decay=cfg.weight_decay)
    return torch.optim.AdamW(params, lr=cfg.lr, weight_decay=cfg.weight_decay)


@torch.no_grad()
def evaluate(model: nn.Module, data: Split, batch_size: int = 128) -> dict[str, float]:
    """Top-1 / overall / mean per-class accuracy of ``model`` on ``data`` (eval mode)."""
    was_training = model.training
    model.eval()
    conf = torch.zeros(data.num_classes, data.num_classes, dtype=torch.long)
    for i in range(0, len(data), batch_size):
        pred = model(data.inputs[i:i + batch_size]).argmax(-1)
        conf += confusion_matrix(pred, data.labels[i:i + batch_size], data.num_classes)
    model.train(was_training)
    return classification_metrics(conf)


def train_encoder(encoder: nn.Module, train: Split, test: Split, cfg: TrainConfig,
                  out_dir: str | Path | None = None) -> dict[str, Any]:
    """Train ``encoder`` + a linear head on ``train``; evaluate on ``test`` after every epoch.

    Writes ``metrics.csv`` (one row per epoch) and ``<modality>_<encoder>.pt`` (encoder
    weights only, loadable with ``FusionModel.load_encoder_weights``) into ``out_dir``.
    Returns ``{"history": [rows], "final": last row, "weights": path or None}``.
    """
    if train.num_classes != test.num_classes:
        raise ValueError(f"train has {train.num_classes} classes, test {test.num_classes}")
    torch.manual_seed(cfg.seed)
    gen = torch.Generator().manual_seed(cfg.seed)
    model = EncoderClassifier(encoder, train.num_classes)
    opt = _optimizer(model.parameters(), cfg)
    steps_per_epoch = max(1, len(train) // cfg.batch_size)  # drop the ragged last batch (BN)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=cfg.lr, total_steps=cfg.epochs * steps_per_epoch,
                                                pct_start=0.1)
    out = Path(out_dir) if out_dir is not None else None
    writer = None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        fh = (out / "metrics.csv").open("w", newline="")
        writer = csv.DictWriter(fh, fieldnames=CSV_FIELDS)
        writer.writeheader()
    history: list[dict[str, Any]] = []
    t_start = time.perf_counter()
    try:
        for epoch in range(1, cfg.epochs + 1):
            model.train()
            perm = torch.randperm(len(train), generator=gen)
            loss_sum, correct, seen = 0.0, 0, 0
            bar = tqdm(range(steps_per_epoch), desc=f"epoch {epoch}/{cfg.epochs}", unit="batch",
                       disable=not cfg.progress, leave=False)
            for step in bar:
                idx = perm[step * cfg.batch_size:(step + 1) * cfg.batch_size]
                x, y = train.inputs[idx], train.labels[idx]
                logits = model(x)
                loss = F.cross_entropy(logits, y)
                opt.zero_grad(set_to_none=True)
                loss.backward()
                opt.step()
                sched.step()
                loss_sum += loss.item() * len(y)
                correct += int((logits.argmax(-1) == y).sum())
                seen += len(y)
                bar.set_postfix(loss=f"{loss_sum / seen:.3f}", acc=f"{correct / seen:.3f}")
            m = evaluate(model, test, cfg.eval_batch_size)
            row = {"epoch": epoch, "train_loss": round(loss_sum / seen, 5), "train_acc": round(correct / seen, 5),
                   "test_top1": round(m["top1"], 5), "test_overall_acc": round(m["overall_acc"], 5),
                   "test_mean_class_acc": round(m["mean_class_acc"], 5),
                   "lr": opt.param_groups[0]["lr"], "seconds": round(time.perf_counter() - t_start, 2)}
            history.append(row)
            if writer is not None:
                writer.writerow(row)
                fh.flush()
            if cfg.progress:
                tqdm.write(f"epoch {epoch}: loss {row['train_loss']:.4f}  test top-1 {row['test_top1']:.4f}  "
                           f"mean class acc {row['test_mean_class_acc']:.4f}")
            if cfg.target_acc is not None and m["top1"] >= cfg.target_acc:
                break
    finally:
        if writer is not None:
            fh.close()
    weights = None
    if out is not None:
        weights = save_encoder(encoder, out / f"{encoder.modality}_{encoder.name}.pt",
                               extra={"train": asdict(cfg), "final": history[-1],
                                      "classes": list(train.class_names)})
    return {"history": history, "final": history[-1], "weights": weights}
