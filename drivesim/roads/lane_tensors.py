"""The lane graph as padded torch tensors, for batched pose look-ups along lanes (traffic, routes)."""
from __future__ import annotations

import torch

from drivesim.roads.geometry import wrap_angle
from scenes import LaneGraph
from scenes.polyline import arc_length


class LaneTensors:
    """Lane polylines padded to a common length P (the last point repeated), with arc lengths.

    ``points`` (L, P, 2), ``cum`` (L, P), ``length`` (L,), ``succ`` (L, S) successor ids padded with −1,
    ``n_succ`` (L,), ``node`` (L,) junction of a connector (−1 for road lanes), ``pred`` (L,) the single
    predecessor of a connector (−1 for road lanes), ``speed_limit`` (L,), ``is_junction`` (L,), ``left`` / ``right`` (L,) the same-direction
    neighbour lanes (−1: none),
    ``shared_start`` (L, L): for two connectors leaving the same lane (a turn and the straight
    on), the arc length along which their centre lines stay closer than ``part_distance`` — a car
    there still occupies the other's path; 0 for every other pair."""

    def __init__(self, graph: LaneGraph, device: torch.device | str = "cpu", part_distance: float = 2.5):
        lanes = graph.lanes
        p_max = max(len(l.points) for l in lanes)
        s_max = max(1, max(len(l.successors) for l in lanes))
        L = len(lanes)
        pts = torch.zeros(L, p_max, 2, dtype=torch.float64)
        cum = torch.zeros(L, p_max, dtype=torch.float64)
        succ = torch.full((L, s_max), -1, dtype=torch.long)
        for l in lanes:
            n = len(l.points)
            c = arc_length(l.points)
            pts[l.index, :n] = torch.from_numpy(l.points)
            pts[l.index, n:] = torch.from_numpy(l.points[-1])
            cum[l.index, :n] = torch.from_numpy(c)
            # padded tail: strictly increasing beyond the end so searchsorted stays in range
            cum[l.index, n:] = float(c[-1]) + torch.arange(1, p_max - n + 1, dtype=torch.float64)
            succ[l.index, : len(l.successors)] = torch.tensor(l.successors, dtype=torch.long)
        self.device = torch.device(device)
        self.points = pts.float().to(self.device)
        self.cum = cum.float().to(self.device)
        self.length = torch.tensor([l.length for l in lanes], dtype=torch.float32, device=self.device)
        self.n_points = torch.tensor([len(l.points) for l in lanes], dtype=torch.long, device=self.device)
        self.succ = succ.to(self.device)
        self.n_succ = (succ >= 0).sum(1).to(self.device)
        self.node = torch.tensor([l.node for l in lanes], dtype=torch.long, device=self.device)
        self.pred = torch.tensor([l.predecessors[0] if l.is_junction else -1 for l in lanes], dtype=torch.long,
                                 device=self.device)
        self.speed_limit = torch.tensor([l.speed_limit for l in lanes], dtype=torch.float32, device=self.device)
        self.is_junction = torch.tensor([l.is_junction for l in lanes], dtype=torch.bool, device=self.device)
        self.left = torch.tensor([l.left for l in lanes], dtype=torch.long, device=self.device)
        self.right = torch.tensor([l.right for l in lanes], dtype=torch.long, device=self.device)
        self.shared_start = self._shared_starts(graph, part_distance)

    def _shared_starts(self, graph: LaneGraph, part_distance: float) -> torch.Tensor:
        out = torch.zeros(len(graph.lanes), len(graph.lanes), device=self.device)
        by_pred: dict[int, list[int]] = {}
        for lane in graph.lanes:
            if lane.is_junction:
                by_pred.setdefault(lane.predecessors[0], []).append(lane.index)
        for group in by_pred.values():
            for a in group:
                for b in group:
                    if a == b:
                        continue
                    s = torch.arange(0.0, float(min(self.length[a], self.length[b])), 0.25, device=self.device)
                    xa, _ = self.pose(torch.full_like(s, a, dtype=torch.long), s)
                    xb, _ = self.pose(torch.full_like(s, b, dtype=torch.long), s)
                    apart = torch.nonzero((xa - xb).norm(dim=-1) > part_distance)
                    out[a, b] = float(s[apart[0, 0]]) if len(apart) else float(s[-1])
        return out

    def pose(self, lane: torch.Tensor, s: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """xy (..., 2) and yaw (...) at arc length ``s`` along ``lane`` (any matching shapes)."""
        shape = lane.shape
        lane_f, s_f = lane.reshape(-1), s.reshape(-1).float()
        cum = self.cum[lane_f]  # (N, P)
        s_f = torch.minimum(s_f.clamp_min(0.0), self.length[lane_f])
        k = torch.searchsorted(cum, s_f[:, None], right=True).squeeze(1) - 1
        k = torch.minimum(k.clamp_min(0), self.n_points[lane_f] - 2)
        rows = torch.arange(len(lane_f), device=lane.device)
        p0, p1 = self.points[lane_f, k], self.points[lane_f, k + 1]
        seg = p1 - p0
        seg_len = seg.norm(dim=-1).clamp_min(1e-9)
        t = ((s_f - cum[rows, k]) / seg_len).clamp(0.0, 1.0)
        xy = p0 + t[:, None] * seg
        yaw = torch.atan2(seg[:, 1], seg[:, 0])
        return xy.reshape(*shape, 2), yaw.reshape(shape)


class LaneLocator:
    """Batched nearest-lane queries in torch (the per-step counterpart of `LaneGraph.locate`)."""

    def __init__(self, graph: LaneGraph, device: torch.device | str = "cpu", heading_weight: float = 4.0):
        f = lambda a: torch.as_tensor(a, dtype=torch.float32, device=device)  # noqa: E731
        self.seg_start, self.seg_dir, self.seg_len = f(graph.seg_start), f(graph.seg_dir), f(graph.seg_len)
        self.seg_heading, self.seg_s0 = f(graph.seg_heading), f(graph.seg_s0)
        self.seg_lane = torch.as_tensor(graph.seg_lane, dtype=torch.long, device=device)
        self.heading_weight = heading_weight
        # x / y components apart: the per-step query then works on (B, S) planes, with no
        # reductions over a size-2 last dimension (slow for thousands of segments)
        self._sx, self._sy = self.seg_start[:, 0].contiguous(), self.seg_start[:, 1].contiguous()
        self._dx, self._dy = self.seg_dir[:, 0].contiguous(), self.seg_dir[:, 1].contiguous()

    def locate(self, xy: torch.Tensor, yaw: torch.Tensor) -> dict[str, torch.Tensor]:
        """For B poses: ``lane``/``s``/``lateral`` (+ left)/``heading_error`` of the best lane by
        distance + heading mismatch, and ``distance`` to the nearest lane of any direction."""
        rx, ry = xy[:, 0:1] - self._sx, xy[:, 1:2] - self._sy  # (B, S) from each segment's start
        t = torch.minimum((rx * self._dx + ry * self._dy).clamp_min(0.0), self.seg_len)
        dist = torch.hypot(rx - t * self._dx, ry - t * self._dy)  # to the foot point
        dyaw = wrap_angle(yaw[:, None] - self.seg_heading)
        best = (dist + self.heading_weight * dyaw.abs()).argmin(1, keepdim=True)  # (B, 1)
        at = lambda x: x.gather(1, best)[:, 0]  # noqa: E731
        seg = best[:, 0]
        return {
            "lane": self.seg_lane[seg],
            "s": self.seg_s0[seg] + at(t),
            "lateral": self._dx[seg] * at(ry) - self._dy[seg] * at(rx),
            "heading_error": at(dyaw),
            "distance": dist.min(1).values,
        }
