"""Per-env routes as padded torch polylines: projection (progress, lateral), look-ahead points, curvature."""
from __future__ import annotations

import torch

from drivesim.roads.geometry import angle_difference
from scenes import Route


class RouteTensors:
    """Routes of B envs padded to a common length R (last point repeated).

    ``points`` (B, R, 2), ``cum`` (B, R) arc length, ``length`` (B,)."""

    def __init__(self, num_envs: int, max_points: int, device: torch.device | str = "cpu"):
        self.device = torch.device(device)
        self.points = torch.zeros(num_envs, max_points, 2, device=self.device)
        self.cum = torch.zeros(num_envs, max_points, device=self.device)
        self.length = torch.ones(num_envs, device=self.device)
        self.count = torch.full((num_envs,), 2, dtype=torch.long, device=self.device)

    def set(self, env: int, route: Route) -> None:
        pts = torch.as_tensor(route.points, dtype=torch.float32)
        n = len(pts)
        if n > self.points.shape[1]:
            raise ValueError(f"route has {n} points; RouteTensors holds at most {self.points.shape[1]}")
        cum = torch.as_tensor(route.s, dtype=torch.float32)
        self.points[env, :n] = pts.to(self.device)
        self.points[env, n:] = pts[-1].to(self.device)
        self.cum[env, :n] = cum.to(self.device)
        self.cum[env, n:] = cum[-1].to(self.device) + torch.arange(1, self.points.shape[1] - n + 1, device=self.device) * 1e-3
        self.length[env] = float(route.length)
        self.count[env] = n

    def project(self, xy: torch.Tensor, s_min: torch.Tensor | None = None,
                s_max: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """Progress s and signed lateral offset (+ left) of points ``xy`` (B, K, 2) on each env's route.

        ``s_min``/``s_max`` ((B,) or (B, K)) restrict the search to route segments overlapping that
        arc-length window. Routes on a grid pass the same place twice (out along one lane, back on
        the other), so a global nearest segment can jump hundreds of metres; progress must be
        searched just around where the car already is."""
        a, b = self.points[:, None, :-1], self.points[:, None, 1:]  # (B, 1, R-1, 2)
        d = b - a
        seg_len = d.norm(dim=-1).clamp_min(1e-6)
        u = d / seg_len[..., None]
        rel = xy[:, :, None, :] - a  # (B, K, R-1, 2)
        t = (rel * u).sum(-1).clamp(min=torch.zeros_like(seg_len), max=seg_len)
        foot = a + t[..., None] * u
        dist = (xy[:, :, None, :] - foot).norm(dim=-1)
        if s_min is not None or s_max is not None:
            seg_s0, seg_s1 = self.cum[:, None, :-1], self.cum[:, None, 1:]
            outside = torch.zeros_like(dist, dtype=torch.bool)
            if s_min is not None:
                outside |= seg_s1 < (s_min if s_min.dim() == 2 else s_min[:, None])[..., None]
            if s_max is not None:
                outside |= seg_s0 > (s_max if s_max.dim() == 2 else s_max[:, None])[..., None]
            dist = dist.masked_fill(outside, float("inf"))
        best = dist.argmin(-1)  # (B, K)
        g = lambda x: torch.gather(x.expand(xy.shape[0], xy.shape[1], -1), 2, best[..., None]).squeeze(-1)  # noqa: E731
        s = g(self.cum[:, None, :-1]) + g(t)
        ux, uy = g(u[..., 0]), g(u[..., 1])
        rx, ry = g(rel[..., 0]), g(rel[..., 1])
        return s, ux * ry - uy * rx

    def point_at(self, s: torch.Tensor) -> torch.Tensor:
        """Points at arc lengths ``s`` (B, K) along each route (clamped to the ends)."""
        s = torch.minimum(s.clamp_min(0.0), self.length[:, None])
        k = torch.searchsorted(self.cum.contiguous(), s.contiguous(), right=True) - 1
        k = torch.minimum(k.clamp_min(0), (self.count - 2)[:, None])
        idx = k[..., None].expand(-1, -1, 2)
        p0 = torch.gather(self.points, 1, idx)
        p1 = torch.gather(self.points, 1, idx + 1)
        c0 = torch.gather(self.cum, 1, k)
        c1 = torch.gather(self.cum, 1, k + 1)
        t = ((s - c0) / (c1 - c0).clamp_min(1e-6)).clamp(0, 1)
        return p0 + t[..., None] * (p1 - p0)

    def heading_at(self, s: torch.Tensor, ds: float = 1.0) -> torch.Tensor:
        p0, p1 = self.point_at(s - ds), self.point_at(s + ds)
        d = p1 - p0
        return torch.atan2(d[..., 1], d[..., 0])

    def curvature_profile(self, s: torch.Tensor, horizon: float, samples: int = 10) -> tuple[torch.Tensor, torch.Tensor]:
        """|curvature| (1/m) of each route on ``samples`` intervals of [s, s + horizon]: (distances ahead
        (samples,), curvature (B, samples)), from heading changes between samples."""
        offs = torch.linspace(0.0, horizon, samples + 1, device=self.device)
        # samples past the route's end would see a zero-length segment (a fake sharp turn): clamp them
        at = torch.minimum(s[:, None] + offs[None], (self.length - 2.5)[:, None])
        h = self.heading_at(at, ds=2.0)
        dh = angle_difference(h[:, 1:], h[:, :-1])
        return offs[:-1], dh.abs() / (horizon / samples)
