"""Batched kinematic bicycle model of the ego vehicle (torch).

Reference point: the rear-axle centre, so the path of that point under a constant steering
angle δ is a circle of radius ``wheelbase / tan(δ)``. Each step integrates the arc exactly
for the step's mean speed (no Euler drift in the turning radius).

Action per env: ``(steer, pedal)`` in [-1, 1]. ``steer`` sets the target wheel angle
``steer · max_steer``, reached at most at ``max_steer_rate``; ``pedal > 0`` accelerates at
``pedal · max_accel``, ``pedal < 0`` brakes at ``|pedal| · max_brake``. Speed is clamped
to ``[0, max_speed]`` (no reverse gear).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import torch

from drivesim.roads.geometry import wrap_angle
from scenes.configtools import from_dict, require

# state columns of VehicleModel.state
X, Y, YAW, SPEED, STEER, ACCEL = range(6)
STATE_DIM = 6


@dataclass
class VehicleConfig:
    """Ego dynamics and body size (metres, seconds, radians)."""

    wheelbase: float = 2.7
    max_steer: float = math.radians(35.0)
    max_steer_rate: float = math.radians(180.0)
    max_accel: float = 3.5
    max_brake: float = 8.0
    max_speed: float = 20.0
    dt: float = 0.05
    length: float = 4.5
    width: float = 1.8
    height: float = 1.5
    rear_overhang: float = 0.9

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | "VehicleConfig" | None, prefix: str = "vehicle") -> "VehicleConfig":
        return from_dict(cls, data, prefix)

    def validate(self, prefix: str) -> None:
        for name in ("wheelbase", "max_steer_rate", "max_accel", "max_brake", "max_speed", "dt",
                     "length", "width", "height"):
            value = getattr(self, name)
            require(value > 0.0, f"{prefix}.{name}", f"must be > 0, got {value}")
        require(0.0 < self.max_steer < math.pi / 2, f"{prefix}.max_steer",
                f"must be in (0, pi/2) rad, got {self.max_steer}")
        require(0.0 <= self.rear_overhang < self.length, f"{prefix}.rear_overhang",
                f"must be in [0, length), got {self.rear_overhang}")
        require(self.wheelbase + self.rear_overhang <= self.length, f"{prefix}.wheelbase",
                "wheelbase + rear_overhang must not exceed length")


def least_braking(pedal: torch.Tensor, speed: torch.Tensor, cfg: VehicleConfig) -> torch.Tensor:
    """``pedal`` with any braking beyond what stops the car within one step cut back to it.

    Speed clamps at 0, so every pedal at or below ``-speed / (max_brake * dt)`` gives the same
    next state: a stopped car's full brake and its pedal 0 are one action. An imitation label
    should name that action once (the least pedal): otherwise a learner that sees -1 at one
    standstill and +1 at the next standing start averages them into not moving off.
    """
    stopping = -speed / (cfg.max_brake * cfg.dt)
    return torch.where(pedal < 0.0, torch.maximum(pedal, stopping), pedal)


def arc(dist: torch.Tensor, steer: torch.Tensor, wheelbase: float) -> tuple[torch.Tensor, torch.Tensor]:
    """``(yaw change, chord)`` of the rear axle driving ``dist`` at wheel angle ``steer``: the exact
    arc, whose chord 2R sin(dyaw/2) = dist * sinc(dyaw/2) lies along the heading at its middle
    (torch.sinc is sin(pi x) / (pi x), finite at 0: the straight line)."""
    dyaw = dist * torch.tan(steer) / wheelbase
    return dyaw, dist * torch.sinc(0.5 * dyaw / math.pi)


class VehicleModel:
    """State (B, 6) = [x, y, yaw, speed, steer, accel] on ``device``; :meth:`step` advances
    all envs by ``cfg.dt`` for a (B, 2) action already in [-1, 1]."""

    def __init__(self, cfg: VehicleConfig, num_envs: int, device: torch.device | str = "cpu"):
        self.cfg = cfg
        self.state = torch.zeros((num_envs, STATE_DIM), dtype=torch.float32, device=device)

    def reset(self, env_idx: torch.Tensor, xy: torch.Tensor, yaw: torch.Tensor,
              speed: torch.Tensor | None = None) -> None:
        """Place envs ``env_idx`` at ``xy`` (b, 2), heading ``yaw`` (b,), at rest or ``speed``."""
        s = torch.zeros((len(env_idx), STATE_DIM), dtype=self.state.dtype, device=self.state.device)
        s[:, X:Y + 1] = xy.to(s)
        s[:, YAW] = yaw.to(s)
        if speed is not None:
            s[:, SPEED] = speed.to(s).clamp(0.0, self.cfg.max_speed)
        self.state[env_idx] = s

    def step(self, action: torch.Tensor) -> torch.Tensor:
        """Advance one ``dt``; returns the new state (also kept in ``self.state``)."""
        c = self.cfg
        s = self.state
        steer_cmd = action[:, 0] * c.max_steer
        pedal = action[:, 1]
        max_delta = c.max_steer_rate * c.dt
        steer = s[:, STEER] + (steer_cmd - s[:, STEER]).clamp(-max_delta, max_delta)
        accel_cmd = pedal * torch.where(pedal >= 0, c.max_accel, c.max_brake)
        v0 = s[:, SPEED]
        v1 = (v0 + accel_cmd * c.dt).clamp(0.0, c.max_speed)
        dist = 0.5 * (v0 + v1) * c.dt  # exact for constant acceleration
        dyaw, chord = arc(dist, steer, c.wheelbase)
        yaw0 = s[:, YAW]
        heading = yaw0 + 0.5 * dyaw
        new = torch.stack([
            s[:, X] + chord * torch.cos(heading),
            s[:, Y] + chord * torch.sin(heading),
            wrap_angle(yaw0 + dyaw),
            v1,
            steer,
            (v1 - v0) / c.dt,
        ], dim=1)
        self.state = new
        return new
