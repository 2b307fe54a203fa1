"""Lane graph: lanes as polylines with links, and the batched queries an env asks every step.

Conventions: right-hand traffic; the signed lateral error is positive to the *left* of the
lane direction; heading error = pose yaw − lane heading, wrapped to (−π, π].
Queries take numpy arrays with a leading batch dimension; everything is vectorised over
poses × lane segments (a town has a few thousand segments), with no Python loop over poses.
"""
from __future__ import annotations

import heapq
from dataclasses import dataclass, field

import numpy as np

from scenes.polyline import arc_length, wrap_angle


@dataclass
class Lane:
    """One lane. ``points`` (N, 2) run in the driving direction.

    ``road`` is the road index for road lanes, −1 for junction connectors; ``node`` is the
    junction a connector crosses (−1 for road lanes); ``turn`` is "straight", "left", "right"
    or "" (road lanes). ``left``/``right`` are the same-direction neighbour lanes (−1: none),
    across which a lane change is legal (dashed white marking)."""

    index: int
    points: np.ndarray
    width: float
    speed_limit: float
    road: int = -1
    node: int = -1
    turn: str = ""
    successors: list[int] = field(default_factory=list)
    predecessors: list[int] = field(default_factory=list)
    left: int = -1
    right: int = -1

    @property
    def is_junction(self) -> bool:
        return self.road < 0

    @property
    def length(self) -> float:
        return float(arc_length(self.points)[-1])


@dataclass
class LaneQuery:
    """Result of `LaneGraph.locate` for B poses (all arrays of shape (B,))."""

    lane: np.ndarray  # nearest lane index
    s: np.ndarray  # arc length along that lane
    lateral: np.ndarray  # signed lateral offset, + left
    heading_error: np.ndarray  # yaw - lane heading, wrapped
    distance: np.ndarray  # |lateral| clipped to the segment (Euclidean distance to the polyline)


class LaneGraph:
    """All lanes of a town plus flat segment arrays for vectorised geometric queries."""

    def __init__(self, lanes: list[Lane]):
        self.lanes = lanes
        starts, ends, lane_of, s0 = [], [], [], []
        for lane in lanes:
            cum = arc_length(lane.points)
            starts.append(lane.points[:-1])
            ends.append(lane.points[1:])
            lane_of.append(np.full(len(lane.points) - 1, lane.index))
            s0.append(cum[:-1])
        self.seg_start = np.concatenate(starts)
        self.seg_end = np.concatenate(ends)
        self.seg_lane = np.concatenate(lane_of)
        self.seg_s0 = np.concatenate(s0)
        d = self.seg_end - self.seg_start
        self.seg_len = np.linalg.norm(d, axis=1)
        self.seg_dir = d / self.seg_len[:, None]
        self.seg_heading = np.arctan2(d[:, 1], d[:, 0])
        self.lane_width = np.array([l.width for l in lanes])
        self.lane_length = np.array([l.length for l in lanes])

    def __len__(self) -> int:
        return len(self.lanes)

    # ------------------------------------------------------------------ geometry queries
    def locate(self, xy: np.ndarray, yaw: np.ndarray | None = None, heading_weight: float = 4.0,
               lanes: np.ndarray | None = None) -> LaneQuery:
        """Nearest lane for each pose. With ``yaw`` given, lanes pointing the other way are
        penalised (``heading_weight`` metres per radian of mismatch), which picks the right lane
        where lanes overlap (junctions, the two directions of a road). ``lanes`` restricts the
        search to a subset of lane indices."""
        xy = np.atleast_2d(np.asarray(xy, dtype=np.float64))
        mask = np.ones(len(self.seg_lane), dtype=bool) if lanes is None else np.isin(self.seg_lane, lanes)
        ss, sd, sl = self.seg_start[mask], self.seg_dir[mask], self.seg_len[mask]
        rel = xy[:, None, :] - ss[None]  # (B, S, 2)
        t = np.clip(np.einsum("bsk,sk->bs", rel, sd), 0.0, sl[None])
        foot = ss[None] + t[..., None] * sd[None]
        dist = np.linalg.norm(xy[:, None, :] - foot, axis=-1)
        score = dist
        if yaw is not None:
            yaw = np.asarray(yaw, dtype=np.float64).reshape(-1)
            herr = np.abs(wrap_angle(yaw[:, None] - self.seg_heading[mask][None]))
            score = dist + heading_weight * herr
        best = np.argmin(score, axis=1)
        rows = np.arange(len(xy))
        seg_idx = np.flatnonzero(mask)[best]
        tt = t[rows, best]
        cross = sd[best, 0] * rel[rows, best, 1] - sd[best, 1] * rel[rows, best, 0]
        herr_out = np.zeros(len(xy)) if yaw is None else wrap_angle(yaw - self.seg_heading[seg_idx])
        return LaneQuery(lane=self.seg_lane[seg_idx], s=self.seg_s0[seg_idx] + tt, lateral=cross,
                         heading_error=herr_out, distance=dist[rows, best])

    def lateral_error(self, xy: np.ndarray, yaw: np.ndarray | None = None) -> np.ndarray:
        return self.locate(xy, yaw).lateral

    def heading_error(self, xy: np.ndarray, yaw: np.ndarray) -> np.ndarray:
        return self.locate(xy, yaw).heading_error

    def pose_at(self, lane: int, s: float) -> tuple[np.ndarray, float]:
        """Point and heading at arc length ``s`` along a lane."""
        pts = self.lanes[lane].points
        cum = arc_length(pts)
        s = float(np.clip(s, 0.0, cum[-1]))
        k = int(np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(pts) - 2))
        d = pts[k + 1] - pts[k]
        seg = np.linalg.norm(d)
        p = pts[k] + (s - cum[k]) / seg * d
        return p, float(np.arctan2(d[1], d[0]))

    # ------------------------------------------------------------------ graph queries
    def neighbours(self, lane: int, lane_changes: bool = True) -> list[int]:
        l = self.lanes[lane]
        out = list(l.successors)
        if lane_changes:
            out += [n for n in (l.left, l.right) if n >= 0]
        return out

    def reachable(self, lane: int, lane_changes: bool = True) -> set[int]:
        seen = {lane}
        stack = [lane]
        while stack:
            u = stack.pop()
            for v in self.neighbours(u, lane_changes):
                if v not in seen:
                    seen.add(v)
                    stack.append(v)
        return seen

    def plan_route(self, start: int, goal: int, lane_changes: bool = False,
                   lane_change_cost: float = 20.0) -> list[int]:
        """Shortest lane sequence from ``start`` to ``goal`` (Dijkstra on lane lengths).

        Routes without lane changes are continuous polylines (each lane ends where its
        successor begins); with ``lane_changes`` a change costs ``lane_change_cost`` metres.
        Raises ValueError when the goal cannot be reached."""
        dist = {start: 0.0}
        prev: dict[int, int] = {}
        heap = [(0.0, start)]
        while heap:
            d, u = heapq.heappop(heap)
            if u == goal:
                break
            if d > dist.get(u, np.inf):
                continue
            l = self.lanes[u]
            steps = [(v, self.lane_length[u]) for v in l.successors]
            if lane_changes:
                steps += [(v, lane_change_cost) for v in (l.left, l.right) if v >= 0]
            for v, w in steps:
                nd = d + w
                if nd < dist.get(v, np.inf):
                    dist[v] = nd
                    prev[v] = u
                    heapq.heappush(heap, (nd, v))
        if goal not in dist:
            raise ValueError(f"no route from lane {start} to lane {goal}")
        path = [goal]
        while path[-1] != start:
            path.append(prev[path[-1]])
        return path[::-1]

    def digest_arrays(self) -> list[np.ndarray]:
        """Arrays that identify the graph exactly (for hashing)."""
        links = []
        for l in self.lanes:
            links += [l.index, l.road, l.node, len(l.successors), *l.successors, l.left, l.right]
        return [self.seg_start, self.seg_end, self.seg_lane.astype(np.int64), self.lane_width,
                np.asarray(links, dtype=np.int64)]


class Route:
    """A drivable lane sequence as one continuous polyline with arc length."""

    def __init__(self, lanes: list[int], graph: LaneGraph, start_s: float = 0.0):
        self.lanes = list(lanes)
        self.start_s = float(start_s)
        pts = [graph.lanes[lanes[0]].points]
        for k in lanes[1:]:
            p = graph.lanes[k].points
            # successive lanes share their joining point exactly; drop the duplicate
            pts.append(p[1:] if np.allclose(p[0], pts[-1][-1]) else p)
        points = np.concatenate(pts)
        cum = arc_length(points)
        # start the route at the spawn point, not at the start of its first lane
        keep = cum > start_s
        first = graph.pose_at(lanes[0], start_s)[0]
        self.points = np.concatenate([first[None], points[keep]])
        self.s = arc_length(self.points)
        self.graph = graph
        d = np.diff(self.points, axis=0)
        self.seg_len = np.linalg.norm(d, axis=1)
        self.seg_dir = d / np.maximum(self.seg_len[:, None], 1e-12)

    @property
    def length(self) -> float:
        return float(self.s[-1])

    def max_gap(self) -> float:
        """Largest distance between consecutive lanes' end and start (0 for a continuous route)."""
        gaps = [0.0]
        for a, b in zip(self.lanes[:-1], self.lanes[1:]):
            gaps.append(float(np.linalg.norm(self.graph.lanes[a].points[-1] - self.graph.lanes[b].points[0])))
        return max(gaps)

    def turns(self) -> list[str]:
        return [self.graph.lanes[k].turn for k in self.lanes if self.graph.lanes[k].is_junction]

    def junctions(self) -> list[tuple[float, float, str]]:
        """``(s_entry, s_exit, turn)`` along the route for each junction it crosses (connectors
        whose turn is left, straight or right; the bends of degree-2 corners are no junctions)."""
        out = []
        offset = -self.start_s  # the route starts start_s metres into its first lane
        for prev, k in zip([None, *self.lanes[:-1]], self.lanes):
            lane = self.graph.lanes[k]
            if prev is not None:  # a gap between lanes (a lane change) adds its length
                offset += float(np.linalg.norm(lane.points[0] - self.graph.lanes[prev].points[-1]))
            if lane.turn in ("left", "straight", "right"):
                out.append((max(offset, 0.0), offset + lane.length, lane.turn))
            offset += lane.length
        return out

    def project(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Arc length along the route and signed lateral offset (+ left) for B points."""
        xy = np.atleast_2d(np.asarray(xy, dtype=np.float64))
        rel = xy[:, None, :] - self.points[None, :-1]
        t = np.clip(np.einsum("bsk,sk->bs", rel, self.seg_dir), 0.0, self.seg_len[None])
        foot = self.points[None, :-1] + t[..., None] * self.seg_dir[None]
        dist = np.linalg.norm(xy[:, None, :] - foot, axis=-1)
        best = np.argmin(dist, axis=1)
        rows = np.arange(len(xy))
        cross = self.seg_dir[best, 0] * rel[rows, best, 1] - self.seg_dir[best, 1] * rel[rows, best, 0]
        return self.s[best] + t[rows, best], cross

    def point_at(self, s: np.ndarray) -> np.ndarray:
        s = np.clip(np.asarray(s, dtype=np.float64), 0.0, self.length)
        return np.stack([np.interp(s, self.s, self.points[:, 0]), np.interp(s, self.s, self.points[:, 1])], -1)
