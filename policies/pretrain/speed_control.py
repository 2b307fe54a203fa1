"""The pedal from a predicted target speed: the model says how fast to go, a fixed controller
turns that and the speedometer into the pedal (as TransFuser and TCP drive a PID from predicted
waypoints).

Why: a BC model that outputs the pedal itself can fit the expert by repeating its last pedal
(the state's acceleration entry) or, without it, stands still where a stop and a pull-away look
alike (Codevilla et al. 2019's inertia). The target speed has neither shortcut: the expert's
own law (:func:`drivesim.expert.pedal_towards`) is ``pedal = least_braking(clamp(gain (v* - v)))``,
so the model only has to read ``v*`` (the limit, the curve ahead, the gap, a red light's stop
line) off the scene and the route. Its head sees the sensor feature and the route signal of the
state, never the ego entries (speed, steering, acceleration), so it cannot echo the car's speed.
"""
from __future__ import annotations

from typing import Sequence

import torch
import torch.nn as nn

from drivesim.expert import ExpertConfig, pedal_towards
from drivesim.sensors.config import EGO_ENTRIES

__all__ = ["PEDAL_SOURCES", "SPEED_GAIN", "TargetSpeedHead", "pedal_towards", "route_columns"]

#: where the BC model's pedal comes from: its actor, or the speed controller of its target-speed head
PEDAL_SOURCES = ("actor", "target_speed")
#: the expert's speed gain, pedal per m/s of speed error
SPEED_GAIN = ExpertConfig.speed_gain


def route_columns(layout: Sequence[str]) -> list[int]:
    """The state columns the target-speed head may read: all but the ego entries."""
    return [i for i, name in enumerate(layout) if name not in EGO_ENTRIES]


class TargetSpeedHead(nn.Module):
    """A small MLP from ``[sensor feature, route columns of the state]`` to the normalised target
    speed: the command and the junction's distance decide how slow a turn must be, which the
    sensor feature alone cannot know."""

    def __init__(self, feature_dim: int, layout: Sequence[str], hidden: int = 64):
        super().__init__()
        self.register_buffer("columns", torch.as_tensor(route_columns(layout), dtype=torch.long), persistent=False)
        self.net = nn.Sequential(nn.Linear(feature_dim + len(self.columns), hidden), nn.ReLU(), nn.Linear(hidden, 1))

    def forward(self, feature: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        return self.net(torch.cat([feature, state[:, self.columns].to(feature.dtype)], dim=-1))
