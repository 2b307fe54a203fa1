"""Pretraining the whole fusion model on an expert dataset: behaviour cloning of the expert's
clean action plus auxiliary label regression, validated on held-out episodes and on towns it did
not train on. The budget is in epochs (or updates); wall time is reported."""
from __future__ import annotations

import csv
import dataclasses
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np
import torch

from policies.pretrain import bc_resume
from policies.pretrain.driving import DrivingDataset
from policies.pretrain.driving_model import AUX_LABELS, REGRESSION_LABELS, DrivingModel
from policies.pretrain.speed_control import PEDAL_SOURCES
from policies.rl.config import PolicyConfig
from policies.rl.stop_signals import StopSignals
from scenes.configtools import require

#: the action's dimensions, in order (the env's ``[steer, pedal]`` in [-1, 1])
ACTIONS = ("steer", "pedal")


@dataclass
class BCConfig:
    """Optimisation of the BC model. ``max_updates`` > 0 stops after that many gradient steps."""

    epochs: int = 10
    max_updates: int = 0
    batch_size: int = 32
    lr: float = 3e-4
    weight_decay: float = 1e-4
    aux_weight: float = 0.5  # weight of the mean normalised label loss beside the action loss
    # the labels the auxiliary heads predict (fusion models only); ``light_red`` and ``speed`` ask the
    # sensor feature for what a stopped car needs to know to go again (Codevilla et al. 2019's inertia)
    aux_labels: tuple[str, ...] = AUX_LABELS
    # where the driving pedal comes from: ``actor`` (its output) or ``target_speed`` (the expert's
    # speed law applied to the target_speed head, which reads the scene and the route, not the
    # ego entries: no copy of the last pedal, no inertia at a standstill; policies.pretrain.speed_control)
    pedal: str = "actor"
    # draw frames with probability ∝ (1 / frequency of their action's bin) ** balance_power
    # (0 = every frame once per epoch): rare actions (hard braking, full throttle from a stop)
    # are a few % of an expert dataset, and plain regression predicts them towards the mean
    balance_power: float = 0.0
    balance_bins: int = 8  # bins per action dimension of that frequency histogram
    # the action dimensions that histogram covers: ``[steer]`` up-weights sharp steering only,
    # without also up-weighting the braking frames the joint histogram favours
    balance_actions: tuple[str, ...] = ACTIONS
    random_shift_pad: int = 4  # as the SAC configs
    save_interval: int = 500  # updates between resume points (and one at every epoch's end); 0 = epochs only
    # 0: every frame decoded in memory; N: frames streamed from the shards, N episodes decoded at
    # a time (policies.pretrain.streaming), for datasets larger than memory
    stream_window: int = 0
    # train on DAgger data another model variant's policy drove (refused by default: a confound)
    allow_other_driver: bool = False
    val_fraction: float = 0.15  # held-out episodes of the training towns
    seed: int = 0
    # overrides of the datasets' sensor config for the model; only the state may change, to
    # fewer entries (e.g. ``sensors.state.ego=[speed,steering]``): images cannot be re-rendered
    sensors: dict = field(default_factory=dict)
    policy: PolicyConfig = field(default_factory=PolicyConfig)

    def validate(self, prefix: str = "") -> None:
        at = f"{prefix}." if prefix else ""
        for name in ("epochs", "batch_size"):
            require(getattr(self, name) >= 1, f"{at}{name}", f"must be >= 1, got {getattr(self, name)}")
        require(self.max_updates >= 0, f"{at}max_updates", f"must be >= 0 (0 = epochs only), got {self.max_updates}")
        require(self.lr > 0, f"{at}lr", f"must be > 0, got {self.lr}")
        require(self.weight_decay >= 0, f"{at}weight_decay", f"must be >= 0, got {self.weight_decay}")
        require(self.aux_weight >= 0, f"{at}aux_weight", f"must be >= 0, got {self.aux_weight}")
        bad = [k for k in self.aux_labels if k not in REGRESSION_LABELS]
        require(not bad, f"{at}aux_labels", f"unknown label {bad[0]!r} (valid: {', '.join(REGRESSION_LABELS)})"
                if bad else "")
        require(self.pedal in PEDAL_SOURCES, f"{at}pedal", f"must be one of {', '.join(PEDAL_SOURCES)}, got "
                f"{self.pedal!r}")
        require(self.pedal == "actor" or ("target_speed" in self.aux_labels and self.policy.fusion is not None),
                f"{at}pedal", "target_speed needs target_speed in aux_labels and a fusion encoder")
        twice = [k for i, k in enumerate(self.aux_labels) if k in self.aux_labels[:i]]
        require(not twice, f"{at}aux_labels", f"names {twice[0]!r} twice" if twice else "")
        require(self.stream_window >= 0, f"{at}stream_window",
                f"must be >= 0 (0 = in memory), got {self.stream_window}")
        require(0.0 <= self.balance_power <= 1.0, f"{at}balance_power", f"must be in [0, 1], got {self.balance_power}")
        require(self.balance_bins >= 2, f"{at}balance_bins", f"must be >= 2, got {self.balance_bins}")
        dims = list(self.balance_actions)
        require(bool(dims) and set(dims) <= set(ACTIONS) and len(set(dims)) == len(dims), f"{at}balance_actions",
                f"must name distinct actions of {list(ACTIONS)}, got {dims}")
        require(self.random_shift_pad >= 0, f"{at}random_shift_pad", f"must be >= 0, got {self.random_shift_pad}")
        require(self.save_interval >= 0, f"{at}save_interval", f"must be >= 0, got {self.save_interval}")
        require(0.0 <= self.val_fraction < 1.0, f"{at}val_fraction", f"must be in [0, 1), got {self.val_fraction}")
        self.policy.validate(f"{at}policy")

    def heads(self) -> tuple[str, ...]:
        """The labels the auxiliary heads regress: ``aux_labels``, none without a fusion encoder."""
        return tuple(self.aux_labels) if self.policy.fusion is not None else ()


def label_stats(ds: DrivingDataset, names: tuple[str, ...]) -> dict[str, tuple[float, float]]:
    return {k: (float(ds.labels[k].float().mean()), float(ds.labels[k].float().std())) for k in names}


def action_balance_weights(action: torch.Tensor, bins: int, power: float,
                           dims: Sequence[str] = ACTIONS) -> torch.Tensor:
    """Per-frame sampling weights (N,), mean 1: ``(1 / n_bin) ** power`` over a joint histogram of
    the action dimensions ``dims`` (names of ACTIONS) in [-1, 1] with ``bins`` bins per dimension
    (inverse-frequency re-sampling of imbalanced regression targets; ``power`` 0.5 is its
    square-root form)."""
    picked = action[:, [ACTIONS.index(d) for d in dims]]
    idx = ((picked.float().clamp(-1, 1) + 1) / 2 * bins).long().clamp_max(bins - 1)
    flat = (idx * bins ** torch.arange(idx.shape[1] - 1, -1, -1)).sum(1)
    counts = torch.bincount(flat, minlength=bins ** idx.shape[1]).float()
    w = counts[flat].pow(-power)
    return w / w.mean()


def losses(model: DrivingModel, obs: Mapping[str, torch.Tensor], action: torch.Tensor,
           labels: Mapping[str, torch.Tensor], aux_weight: float) -> tuple[torch.Tensor, dict[str, float]]:
    pred_action, preds = model(obs)
    action_loss = torch.nn.functional.mse_loss(pred_action, action)
    total = action_loss
    parts = {"action_loss": float(action_loss.detach())}
    if preds:
        target = model.normalise(labels)
        aux = torch.stack([torch.nn.functional.smooth_l1_loss(preds[k], target[k]) for k in preds]).mean()
        total = total + aux_weight * aux
        parts["aux_loss"] = float(aux.detach())
    return total, parts


@torch.no_grad()
def predictions(model: DrivingModel, ds: DrivingDataset, batch_size: int = 128
                ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The model's deterministic driving actions (N, 2) and its aux predictions ``{label: (N,)}`` in the
    labels' units, on every frame of ``ds`` in order, without augmentation."""
    model.eval()
    pad, ds.random_shift_pad = ds.random_shift_pad, 0
    actions, aux = [], {k: [] for k in model.aux_labels}
    try:
        for i in range(0, len(ds), batch_size):
            obs, _, _ = ds.batch(torch.arange(i, min(i + batch_size, len(ds))))
            action, preds = model(obs)
            actions.append(model.driving_action(action, preds, obs.get("state")))
            for k, v in model.denormalise(preds).items():
                aux[k].append(v)
    finally:
        ds.random_shift_pad = pad
    return torch.cat(actions).numpy(), {k: torch.cat(v).numpy() for k, v in aux.items()}


def evaluate(model: DrivingModel, ds: DrivingDataset, batch_size: int = 128) -> dict[str, float]:
    """Mean absolute errors on ``ds`` (no augmentation): the action (steer, pedal) and each label
    in its own units."""
    action, aux = predictions(model, ds, batch_size)
    expert = ds.action.numpy()
    out = {f"mae_{name}": float(np.abs(action[:, i] - expert[:, i]).mean()) for i, name in enumerate(ACTIONS)}
    out.update({f"mae_{k}": float(np.abs(v - ds.labels[k].float().numpy()).mean()) for k, v in aux.items()})
    return out


class BCStopped(Exception):
    """A stop signal (SIGTERM, Ctrl-C) ended a BC run after it saved its resume point."""

    def __init__(self, signal_name: str, updates: int):
        super().__init__(f"stopped by {signal_name} at update {updates}")
        self.signal_name, self.updates = signal_name, updates


def train_bc(train: DrivingDataset, validations: Mapping[str, DrivingDataset], cfg: BCConfig, out: Path,
             extra: Mapping[str, Any] | None = None, log: Callable[[str], None] = print,
             made_with: Mapping[str, Any] | None = None, resume_from: Mapping[str, Any] | None = None
             ) -> dict[str, Any]:
    """Train, evaluating after every epoch; writes ``metrics.csv`` and ``bc.pt`` (last epoch) under
    ``out``. Returns the last metrics row. Every ``cfg.save_interval`` updates, at every epoch's end
    and on SIGTERM / Ctrl-C (then :class:`BCStopped` is raised) the resume point is saved
    (:mod:`policies.pretrain.bc_resume`, with ``made_with``); ``resume_from`` (one read by
    :func:`bc_resume.read`) goes on from it, and the run ends as an uninterrupted one would
    (bit-identical on one thread)."""
    torch.manual_seed(cfg.seed)
    np.random.seed(cfg.seed)
    spec = train.obs_spec()
    aux = cfg.heads()
    policy_cfg = cfg.policy
    if (policy_cfg.actor_branches != "none" or cfg.pedal != "actor") and not policy_cfg.state_layout:  # in the file
        policy_cfg = dataclasses.replace(policy_cfg, state_layout=tuple(train.metas[0].get("state_layout") or ()))
    model = DrivingModel(spec, policy_cfg, int(train.action.shape[1]), label_stats(train, aux), aux, cfg.pedal)
    params = [p for n, p in model.named_parameters() if not n.startswith(("policy.critic", "policy.encoder_target"))]
    opt = torch.optim.AdamW(params, lr=cfg.lr, weight_decay=cfg.weight_decay, fused=True)
    per_epoch = math.ceil(len(train) / cfg.batch_size)
    total = cfg.epochs * per_epoch if not cfg.max_updates else min(cfg.max_updates, cfg.epochs * per_epoch)
    # a warm-up of 10 %, but at least 1.5 updates: shorter ones divide by zero inside OneCycleLR
    warmup = 0.1 if total >= 20 else min(0.9, 1.5 / total)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=cfg.lr, total_steps=total, pct_start=warmup)
    out.mkdir(parents=True, exist_ok=True)
    gen = torch.Generator().manual_seed(cfg.seed)
    weights = action_balance_weights(train.action, cfg.balance_bins, cfg.balance_power, cfg.balance_actions) \
        if cfg.balance_power else None
    made_with = dict(made_with or {})
    p = bc_resume.restore(resume_from, model, opt, sched, gen) if resume_from else bc_resume.Progress()
    if resume_from:
        log(f"resumed at epoch {p.epoch}, update {p.updates} of {total}")
    t0 = time.time() - p.seconds

    def save() -> None:
        p.seconds = time.time() - t0
        bc_resume.save(out, model, opt, sched, gen, p, made_with)

    with StopSignals() as signals:
        while p.epoch <= cfg.epochs and (p.updates < total or p.order is not None):
            model.train()
            if p.order is None:
                p.order = train.epoch_order(gen, weights)
                p.position, p.sums, p.batches = 0, {}, 0
            while p.position < len(p.order) and p.updates < total:
                obs, action, labels = train.batch(p.order[p.position:p.position + cfg.batch_size])
                loss, parts = losses(model, obs, action, labels, cfg.aux_weight)
                opt.zero_grad(set_to_none=True)
                loss.backward()
                torch.nn.utils.clip_grad_norm_(params, 10.0)
                opt.step()
                sched.step()
                p.position += cfg.batch_size
                p.updates += 1
                p.batches += 1
                for k, v in parts.items():
                    p.sums[k] = p.sums.get(k, 0.0) + v
                if signals.received is not None:
                    save()
                    raise BCStopped(signals.name, p.updates)
                if cfg.save_interval and p.updates % cfg.save_interval == 0:
                    save()
            row: dict[str, Any] = {"epoch": p.epoch, "updates": p.updates,
                                   **{f"train_{k}": v / max(p.batches, 1) for k, v in p.sums.items()}}
            for name, ds in validations.items():
                row.update({f"{name}_{k}": v for k, v in evaluate(model, ds).items()})
            row["seconds"] = time.time() - t0
            p.rows.append(row)
            log(_row_line(row))
            p.order, p.epoch = None, p.epoch + 1
            save()
            if p.updates >= total:
                break
    rows = p.rows
    with open(out / "metrics.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[-1]))
        writer.writeheader()
        writer.writerows(rows)
    model.save(out / "bc.pt", {**dict(extra or {}), "label_stats": label_stats(train, model.aux_labels),
                               "metrics": rows[-1]})
    return rows[-1]


def _row_line(row: Mapping[str, Any]) -> str:
    keys = [k for k in row if k.endswith(("action_loss", "aux_loss", "mae_steer", "mae_pedal", "mae_lateral_error",
                                          "mae_lead_distance"))]
    return f"epoch {row['epoch']:>3} updates {row['updates']:>6} " + " ".join(
        f"{k} {row[k]:.4f}" for k in keys) + f" ({row['seconds']:.0f} s)"
