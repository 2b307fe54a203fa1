"""RouteTracker: each env's route, where the ego is along it, and the waypoints ahead.

One object for everything the envs ask of a route: the geometry queries of
:class:`~drivesim.roads.route_tensors.RouteTensors` (projection, points, headings, curvature) that
metrics and the expert use, the ego's arc-length position ``s`` (searched only around where
the car already is, so a route that passes the same place twice is not short-cut), and the
waypoints of the ``state`` observation.
"""
from __future__ import annotations

from typing import Any, Sequence

import numpy as np
import torch

from drivesim.roads.geometry import resample_polyline
from drivesim.roads.route_plan import DEFAULT_SPACING_M, RoutePlan
from drivesim.roads.route_tensors import RouteTensors
from scenes.polyline import arc_length

WAYPOINT_WINDOW = 32  # waypoints searched ahead of the last one per step
#: CARLA's high-level route commands, in the order of the ``state`` sensor's one-hot
COMMANDS = ("follow", "left", "straight", "right")


class Polyline:
    """A bare route: a (M, 2) polyline with its arc length (the surface RouteTensors.set reads)."""

    def __init__(self, points: Any):
        self.points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        self.s = arc_length(self.points)

    @property
    def length(self) -> float:
        return float(self.s[-1])


class RouteTracker(RouteTensors):
    """Routes of B envs (see :class:`RouteTensors`), the ego's progress ``s`` (B,) along them and
    a waypoint cursor over the route resampled every ``waypoint_spacing`` metres, and the sparse
    plan (:class:`~drivesim.roads.route_plan.RoutePlan`, a point every ``plan_spacing`` metres)."""

    def __init__(self, num_envs: int, device: torch.device | str, waypoint_spacing: float, max_points: int = 2,
                 plan_spacing: float = DEFAULT_SPACING_M):
        super().__init__(num_envs, max_points, device)
        self.waypoint_spacing = waypoint_spacing
        self.plan = RoutePlan(num_envs, self.device, plan_spacing)
        self.s = torch.zeros(num_envs, device=self.device)
        self._routes: list[Any] = [None] * num_envs
        self._waypoints: torch.Tensor | None = None  # (B, W, 2) padded with the last point
        self._waypoint_idx = torch.zeros(num_envs, dtype=torch.long, device=self.device)
        # junctions along each route: (B, J, 2) entry/exit arc length (padded with +inf), (B, J) turn
        self._junction_s = torch.full((num_envs, 1, 2), float("inf"), device=self.device)
        self._junction_turn = torch.zeros((num_envs, 1), dtype=torch.long, device=self.device)

    def reserve(self, max_points: int) -> None:
        """Make room for routes of up to ``max_points`` points (re-laying the routes already set)."""
        if max_points <= self.points.shape[1]:
            return
        RouteTensors.__init__(self, len(self.s), max_points, self.device)
        for env, route in enumerate(self._routes):
            if route is not None:
                RouteTensors.set(self, env, route)

    def set_routes(self, env_idx: torch.Tensor, routes: Sequence[Any] | torch.Tensor) -> None:
        """New routes for envs ``env_idx``: scenes ``Route`` objects, (M, 2) polylines or a
        (b, M, 2) tensor. Their progress and waypoint cursors restart at 0."""
        if isinstance(routes, torch.Tensor):
            routes = routes.detach().cpu().numpy()
        routes = [r if hasattr(r, "s") else Polyline(r) for r in routes]
        if len(routes) != len(env_idx) or any(len(r.points) == 0 for r in routes):
            raise ValueError(f"expected {len(env_idx)} non-empty routes, got {len(routes)}")
        self.reserve(max(len(r.points) for r in routes))
        for env, route in zip(env_idx.tolist(), routes):
            self._routes[env] = route
            self.set(env, route)
        self.s[env_idx] = 0.0
        self._set_waypoints(env_idx, [resample_polyline(r.points, self.waypoint_spacing) for r in routes])
        self._set_junctions(env_idx, [r.junctions() if hasattr(r, "junctions") else [] for r in routes])
        self.plan.set(env_idx, routes)

    def advance(self, xy: torch.Tensor, back: float, ahead: float) -> tuple[torch.Tensor, torch.Tensor]:
        """Project points ``xy`` (B, 2) onto the routes within [s - back, s + ahead] and move ``s``
        there: (progress (B,), signed lateral offset (B,), + left)."""
        progress, lateral = self.project(xy[:, None], self.s - back, self.s + ahead)
        self.s = progress[:, 0]
        return self.s, lateral[:, 0]

    def next_waypoints_ego(self, k: int, vehicle_state: torch.Tensor) -> torch.Tensor:
        """The ``k`` waypoints after the one nearest the ego, (B, k, 2) in the ego frame. The cursor
        only moves forward, searched in a window of waypoints ahead."""
        route = self._waypoints
        m = route.shape[1]
        xy = vehicle_state[:, :2]
        ahead = (self._waypoint_idx.unsqueeze(1) + torch.arange(WAYPOINT_WINDOW, device=self.device)).clamp(max=m - 1)
        cand = route.gather(1, ahead.unsqueeze(-1).expand(-1, -1, 2))
        nearest = (cand - xy.unsqueeze(1)).norm(dim=-1).argmin(dim=1)
        self._waypoint_idx = ahead.gather(1, nearest.unsqueeze(1)).squeeze(1)
        idx = (self._waypoint_idx.unsqueeze(1) + 1 + torch.arange(k, device=self.device)).clamp(max=m - 1)
        pts = route.gather(1, idx.unsqueeze(-1).expand(-1, -1, 2)) - xy.unsqueeze(1)
        yaw = vehicle_state[:, 2:3]
        c, sn = torch.cos(yaw), torch.sin(yaw)
        return torch.stack([c * pts[..., 0] + sn * pts[..., 1], -sn * pts[..., 0] + c * pts[..., 1]], -1)

    def command(self, horizon: float) -> tuple[torch.Tensor, torch.Tensor]:
        """The high-level command of the next junction (CARLA's): ``(command (B,) long, distance
        (B,))``. The command is :data:`COMMANDS`' index of the junction's turn once its entry is
        within ``horizon`` metres (and while the ego is inside it), else ``follow``; the distance
        is to the entry, 0 inside the junction, capped at ``horizon``."""
        upcoming = self._junction_s[..., 1] > self.s[:, None]
        dist = torch.where(upcoming, (self._junction_s[..., 0] - self.s[:, None]).clamp(min=0.0),
                           torch.full_like(self._junction_s[..., 0], float("inf")))
        nearest, j = dist.min(dim=1)
        turn = self._junction_turn.gather(1, j[:, None])[:, 0]
        command = torch.where(nearest <= horizon, turn, torch.zeros_like(turn))
        return command, nearest.clamp(max=horizon)

    def _set_junctions(self, env_idx: torch.Tensor, junctions: list[list[tuple[float, float, str]]]) -> None:
        need = max(1, max(len(j) for j in junctions))
        if need > self._junction_s.shape[1]:  # grow, padding every route with "no junction"
            extra = need - self._junction_s.shape[1]
            self._junction_s = torch.cat([self._junction_s, self._junction_s.new_full(
                (len(self.s), extra, 2), float("inf"))], dim=1)
            self._junction_turn = torch.cat([self._junction_turn, self._junction_turn.new_zeros(
                (len(self.s), extra))], dim=1)
        width = self._junction_s.shape[1]
        spans = np.full((len(junctions), width, 2), np.inf, dtype=np.float32)
        turns = np.zeros((len(junctions), width), dtype=np.int64)
        for row, route_junctions in enumerate(junctions):
            for i, (s_in, s_out, turn) in enumerate(route_junctions):
                spans[row, i] = (s_in, s_out)
                turns[row, i] = COMMANDS.index(turn)
        self._junction_s[env_idx] = torch.as_tensor(spans, device=self.device)
        self._junction_turn[env_idx] = torch.as_tensor(turns, device=self.device)

    def _set_waypoints(self, env_idx: torch.Tensor, dense: list[np.ndarray]) -> None:
        m = max(len(d) for d in dense)
        if self._waypoints is None:
            self._waypoints = torch.zeros((len(self.s), m, 2), dtype=torch.float32, device=self.device)
        elif m > self._waypoints.shape[1]:  # grow the buffer, padding old routes with their end
            pad = self._waypoints[:, -1:].expand(-1, m - self._waypoints.shape[1], -1)
            self._waypoints = torch.cat([self._waypoints, pad], dim=1)
        m = self._waypoints.shape[1]
        padded = np.stack([np.concatenate([d, np.repeat(d[-1:], m - len(d), 0)]) for d in dense])
        self._waypoints[env_idx] = torch.as_tensor(padded, dtype=torch.float32, device=self.device)
        self._waypoint_idx[env_idx] = 0
