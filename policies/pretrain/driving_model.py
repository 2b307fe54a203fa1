"""The behaviour-cloning model: SAC's own actor-critic network (so its weights load into SAC by
name) plus auxiliary heads that read the per-step labels off the fused *sensor* feature (not the
state vector, which would give some away), as TransFuser's auxiliary losses do.

A BC file (``bc.pt``) holds plain data and tensors only, so it loads with
``torch.load(weights_only=True)``: loading one never runs code from it.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Mapping, Sequence

import torch
import torch.nn as nn

from drivesim.dataset.labels import LABELS
from drivesim.dataset.path_labels import PATH_LABELS
from drivesim.world.vehicle import VehicleConfig
from policies.pretrain.speed_control import PEDAL_SOURCES, SPEED_GAIN, TargetSpeedHead, pedal_towards
from policies.rl.bc_file import FORMAT, BCFileError, read_bc_file
from policies.rl.checkpoint import spec_to_plain
from policies.rl.config import PolicyConfig, section_kwargs, to_plain
from policies.rl.networks import ObsSpec, SACActorCritic
from scenes.configtools import from_dict

#: labels the auxiliary heads predict from the sensor feature by default (perception targets)
AUX_LABELS = ("lateral_error", "heading_error", "junction_distance", "lead_distance", "lead_relative_speed",
              "curvature_ahead")
#: every label a head may regress (``BCConfig.aux_labels``): the dataset's labels but the command's
#: index, and the path ahead its expert episodes give (:mod:`drivesim.dataset.path_labels`)
REGRESSION_LABELS = tuple(k for k in LABELS if k != "command") + tuple(PATH_LABELS)


def spec_from_plain(plain: Mapping[str, Any]) -> ObsSpec:
    return {k: (tuple(shape), getattr(torch, dtype)) for k, (shape, dtype) in plain.items()}


class DrivingModel(nn.Module):
    """``policy`` (a :class:`SACActorCritic`) and one linear head per auxiliary label
    (``aux_labels``) on ``policy.encoder.sensor_features``; labels are predicted normalised by
    ``label_stats``. With ``pedal="target_speed"`` the ``target_speed`` head is a
    :class:`TargetSpeedHead` (it also reads the state's route columns) and :meth:`act_inference`
    takes the pedal from it through the expert's speed law instead of from the actor."""

    def __init__(self, spec: ObsSpec, policy_cfg: PolicyConfig, num_actions: int = 2,
                 label_stats: Mapping[str, tuple[float, float]] | None = None,
                 aux_labels: Sequence[str] = AUX_LABELS, pedal: str = "actor") -> None:
        super().__init__()
        if pedal not in PEDAL_SOURCES:
            raise ValueError(f"pedal: must be one of {', '.join(PEDAL_SOURCES)}, got {pedal!r}")
        name, kwargs = section_kwargs(policy_cfg)
        if name != "SACActorCritic":
            raise ValueError(f"policy.class_name: the BC model is a SACActorCritic, got {name!r}")
        self.policy_cfg = policy_cfg
        self.spec = dict(spec)
        self.policy = SACActorCritic(spec, num_actions, **kwargs)
        encoder = self.policy.encoder
        self.aux_labels = tuple(aux_labels) if encoder.fusion is not None else ()
        feat = encoder.proj[0].out_features if encoder.proj is not None else \
            (encoder.fusion.feature_dim if encoder.fusion is not None else 0)
        self.pedal = pedal
        if pedal == "target_speed":
            layout = list(policy_cfg.state_layout)
            if "target_speed" not in self.aux_labels or "speed" not in layout:
                raise ValueError("pedal: target_speed needs a fusion encoder, target_speed in aux_labels and the "
                                 f"speed in the state (state layout {layout})")
            self.speed_column = layout.index("speed")
        self.aux = nn.ModuleDict({k: TargetSpeedHead(feat, policy_cfg.state_layout)
                                  if (k, pedal) == ("target_speed", "target_speed") else nn.Linear(feat, 1)
                                  for k in self.aux_labels})
        stats = dict(label_stats or {})
        self.register_buffer("label_mean", torch.tensor([float(stats.get(k, (0.0, 1.0))[0]) for k in self.aux_labels]))
        self.register_buffer("label_std", torch.tensor([max(float(stats.get(k, (0.0, 1.0))[1]), 1e-3)
                                                        for k in self.aux_labels]))

    def forward(self, obs: Mapping[str, torch.Tensor]) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """``(deterministic action (B, A), {label: normalised prediction (B,)})``."""
        f, h = self.policy.encoder.features(obs)
        preds: dict[str, torch.Tensor] = {}
        for k in self.aux_labels:
            head = self.aux[k]
            preds[k] = (head(f, obs["state"]) if isinstance(head, TargetSpeedHead) else head(f))[:, 0]
        return self.policy.actor.deterministic(h), preds

    def normalise(self, labels: Mapping[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        return {k: (labels[k].float() - self.label_mean[i]) / self.label_std[i] for i, k in enumerate(self.aux_labels)}

    def denormalise(self, preds: Mapping[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        return {k: preds[k] * self.label_std[i] + self.label_mean[i] for i, k in enumerate(self.aux_labels)}

    @torch.no_grad()
    def act_inference(self, obs: Mapping[str, torch.Tensor], vehicle: VehicleConfig | None = None) -> torch.Tensor:
        """The deterministic action; with ``pedal="target_speed"`` its pedal is the speed law's for
        the predicted target speed at the state's speed (``vehicle``: the car's braking limits)."""
        if self.pedal == "actor":
            return self.policy.act_inference(obs)
        action, preds = self(obs)
        return self.driving_action(action, preds, obs["state"], vehicle)

    def driving_action(self, action: torch.Tensor, preds: Mapping[str, torch.Tensor], state: torch.Tensor | None,
                       vehicle: VehicleConfig | None = None) -> torch.Tensor:
        """The action the car is driven with, from :meth:`forward`'s output: ``action`` itself, or
        with ``pedal="target_speed"`` its pedal replaced by the speed law's."""
        if self.pedal == "actor":
            return action
        target = self.denormalise(preds)["target_speed"]
        pedal = pedal_towards(target, state[:, self.speed_column].float(), vehicle or VehicleConfig(), SPEED_GAIN)
        return torch.cat([action[:, :1], pedal[:, None].to(action.dtype), action[:, 2:]], dim=-1)

    def save(self, path: str | os.PathLike, extra: Mapping[str, Any] | None = None) -> Path:
        """Write the BC file atomically (plain data and tensors only)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        payload = {"format": FORMAT, "policy_config": to_plain(self.policy_cfg), "obs_spec": spec_to_plain(self.spec),
                   "num_actions": self.policy.num_actions, "aux_labels": list(self.aux_labels),
                   "pedal": self.pedal,
                   "state_dict": self.state_dict(), **to_plain(dict(extra or {}))}
        tmp = path.with_name(path.name + ".tmp")
        torch.save(payload, tmp)
        os.replace(tmp, path)
        return path


def load_bc_model(path: str | os.PathLike, map_location: str | torch.device = "cpu") -> tuple[DrivingModel, dict]:
    """The :class:`DrivingModel` a BC file holds, in eval mode, and the file's contents."""
    payload = read_bc_file(path, map_location)
    try:
        cfg = from_dict(PolicyConfig, payload["policy_config"], "policy")
        stats = {k: tuple(v) for k, v in payload.get("label_stats", {}).items()}
        model = DrivingModel(spec_from_plain(payload["obs_spec"]), cfg, int(payload["num_actions"]), stats,
                             payload.get("aux_labels", AUX_LABELS),  # files from before the key: the default heads
                             payload.get("pedal", "actor"))
        model.load_state_dict(payload["state_dict"])
    except (ValueError, RuntimeError, TypeError) as e:
        raise BCFileError(f"{path}: does not build a BC model ({e})") from None
    return model.to(map_location).eval(), payload
