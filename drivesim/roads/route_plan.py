"""The sparse route plan of the ``state`` sensor's ``target`` route signal.

The CARLA leaderboard hands an agent its route as a *global plan*: the dense route downsampled
to a point every ~50 m, keeping the points where the road option changes (a junction's entry
and exit). TransFuser and TCP then drive towards the plan's next point that is at least
7.5 m away. :class:`RoutePlan` holds that plan for B envs and answers the target point; it
never sees the dense route between its points, so the target carries no lane geometry.
"""
from __future__ import annotations

from typing import Any, Sequence

import numpy as np
import torch

#: the leaderboard's global plan spacing (its route downsampling) and TransFuser's min distance
DEFAULT_SPACING_M = 50.0
DEFAULT_MIN_AHEAD_M = 7.5


def plan_points(points: np.ndarray, s: np.ndarray, junctions: Sequence[tuple[float, float, str]],
                spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """A route's sparse plan: ``(xy (P, 2), s (P,))`` at every ``spacing`` metres of arc length,
    at each junction's entry and exit, and at the route's end (the goal), in order."""
    length = float(s[-1])
    marks = list(np.arange(spacing, length, spacing))
    for s_in, s_out, _ in junctions:
        marks += [min(max(s_in, 0.0), length), min(s_out, length)]
    marks.append(length)
    at = np.unique(np.round(np.asarray(marks, dtype=np.float64), 3))
    at = at[at > 0.0]
    xy = np.stack([np.interp(at, s, points[:, 0]), np.interp(at, s, points[:, 1])], axis=1)
    return xy, at


class RoutePlan:
    """The sparse plans of B envs' routes, padded with each route's goal."""

    def __init__(self, num_envs: int, device: torch.device | str, spacing: float = DEFAULT_SPACING_M):
        self.spacing = spacing
        self.device = torch.device(device)
        self.xy = torch.zeros((num_envs, 1, 2), device=self.device)
        self.s = torch.zeros((num_envs, 1), device=self.device)

    def set(self, env_idx: torch.Tensor, routes: Sequence[Any]) -> None:
        """New plans for envs ``env_idx`` from routes with ``points``, ``s`` and optionally
        ``junctions()`` (a scenes ``Route``)."""
        plans = [plan_points(r.points, r.s, r.junctions() if hasattr(r, "junctions") else [], self.spacing)
                 for r in routes]
        need = max(len(s) for _, s in plans)
        if need > self.s.shape[1]:  # grow, padding the other routes with their goal
            extra = need - self.s.shape[1]
            self.xy = torch.cat([self.xy, self.xy[:, -1:].expand(-1, extra, -1)], dim=1)
            self.s = torch.cat([self.s, self.s[:, -1:].expand(-1, extra)], dim=1)
        width = self.s.shape[1]
        for env, (xy, s) in zip(env_idx.tolist(), plans):
            pad = width - len(s)
            self.xy[env] = torch.as_tensor(np.concatenate([xy, np.repeat(xy[-1:], pad, 0)]), dtype=torch.float32)
            self.s[env] = torch.as_tensor(np.concatenate([s, np.repeat(s[-1:], pad)]), dtype=torch.float32)

    def target(self, ego_s: torch.Tensor, min_ahead: float) -> torch.Tensor:
        """(B, 2) world frame: the first plan point at least ``min_ahead`` metres of route ahead
        of ``ego_s`` (B,), else the goal."""
        ahead = self.s >= (ego_s[:, None] + min_ahead)
        first = torch.where(ahead.any(1), ahead.float().argmax(1), torch.full_like(ego_s, self.s.shape[1] - 1).long())
        return self.xy.gather(1, first[:, None, None].expand(-1, 1, 2))[:, 0]


def to_ego_frame(xy: torch.Tensor, vehicle_state: torch.Tensor, position_noise: torch.Tensor | None = None
                 ) -> torch.Tensor:
    """World points ``xy`` (B, 2) in the ego frame (x forward, y left) of ``vehicle_state``; a
    GPS-like ``position_noise`` (B, 2) shifts the ego position it is measured from."""
    ego = vehicle_state[:, :2] if position_noise is None else vehicle_state[:, :2] + position_noise
    d = xy - ego
    c, sn = torch.cos(vehicle_state[:, 2]), torch.sin(vehicle_state[:, 2])
    return torch.stack([c * d[:, 0] + sn * d[:, 1], -sn * d[:, 0] + c * d[:, 1]], dim=1)
