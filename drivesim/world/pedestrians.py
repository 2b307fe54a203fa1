"""Pedestrians (``world.pedestrians``): walkers on the sidewalks who cross at zebra crossings.

Every road longer than 40 m gets a zebra crossing half way along. Each walker belongs to one
road: it walks along a sidewalk to the crossing, waits at the curb until no vehicle would reach
the crossing within its crossing time plus ``gap_s`` (gap acceptance; the ego counts), crosses,
walks on along the other sidewalk, turns and comes back. With ``jaywalk_probability`` a trip
crosses at a random spot instead, with the same gap acceptance.

- NPCs yield: a walker on the road is a standing obstacle on every lane of its road
  (``Traffic.step(obstacles=...)``). The expert stops for a walker on the road ahead.
- The ego hitting a walker is an infraction (CARLA 0.50 on the driving score) and ends the
  episode. Walkers are box figures (body and head) that every sensor sees; the semantic camera
  labels them ``pedestrian``. Off by default.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import sapien
import torch

from drivesim import maniskill_adapter as ms
from drivesim.town_builder import mesh_actor
from scenes.configtools import require
from scenes.mesh import MeshBuilder
from scenes.polyline import arc_length
from scenes.town import Town

PENALTY_PEDESTRIAN = 0.50
HALF = (0.25, 0.3)  # footprint half extents (m), along and across its heading
WALK, WAIT, CROSS, LEAVE, STAND = 0, 1, 2, 3, 4  # STAND: placed by a script (place_standing)
HIDDEN_Z = -60.0
MIN_ROAD = 40.0
COLOURS = ((0.8, 0.2, 0.2), (0.2, 0.5, 0.8), (0.85, 0.75, 0.2), (0.3, 0.6, 0.3), (0.6, 0.3, 0.6), (0.9, 0.5, 0.2))


@dataclass
class PedestrianConfig:
    """``count`` walkers per env; speeds in m/s, times in s."""

    enabled: bool = False
    count: int = 12
    speed: tuple[float, float] = (1.0, 1.6)
    jaywalk_probability: float = 0.05
    gap_s: float = 2.0
    min_wait_s: float = 1.0

    def validate(self, prefix: str) -> None:
        require(0 <= self.count <= 64, f"{prefix}.count", f"must be in [0, 64], got {self.count}")
        lo, hi = self.speed
        require(0.3 <= lo <= hi <= 3.0, f"{prefix}.speed", f"must satisfy 0.3 <= min <= max <= 3, got {self.speed}")
        require(0.0 <= self.jaywalk_probability <= 1.0, f"{prefix}.jaywalk_probability",
                f"must be in [0, 1], got {self.jaywalk_probability}")
        require(0.0 <= self.gap_s <= 30.0, f"{prefix}.gap_s", f"must be in [0, 30], got {self.gap_s}")
        require(0.0 <= self.min_wait_s <= 60.0, f"{prefix}.min_wait_s", f"must be in [0, 60], got {self.min_wait_s}")


class _Road:
    """A road's centreline in metres along it, its crossing and its lanes (for NPC obstacles)."""

    def __init__(self, index: int, points: np.ndarray, lanes: list[tuple[int, np.ndarray]]):
        self.index, self.points, self.cum = index, points, arc_length(points)
        self.length = float(self.cum[-1])
        self.crossing = self.length / 2
        self.lanes = [(lane, pts, arc_length(pts)) for lane, pts in lanes]

    def frame(self, u: float) -> tuple[np.ndarray, np.ndarray]:
        """Point and unit direction of the centreline at ``u`` metres."""
        k = int(np.clip(np.searchsorted(self.cum, u) - 1, 0, len(self.points) - 2))
        d = self.points[k + 1] - self.points[k]
        seg = max(float(np.linalg.norm(d)), 1e-9)
        t = np.clip((u - self.cum[k]) / seg, 0.0, 1.0)
        return self.points[k] + t * d, d / seg

    def xy(self, u: float, d: float) -> np.ndarray:
        p, t = self.frame(u)
        return p + d * np.array([-t[1], t[0]])

    def lane_positions(self, xy: np.ndarray) -> list[tuple[int, float]]:
        """(lane, arc length) of the point ``xy`` projected onto each lane of the road."""
        out = []
        for lane, pts, cum in self.lanes:
            a, b = pts[:-1], pts[1:]
            d = b - a
            t = np.clip(((xy - a) * d).sum(1) / np.maximum((d * d).sum(1), 1e-9), 0.0, 1.0)
            k = int(np.argmin(np.linalg.norm(a + t[:, None] * d - xy, axis=1)))
            out.append((lane, float(cum[k] + t[k] * np.linalg.norm(d[k]))))
        return out


class Pedestrians:
    """The walkers of ``num_envs`` envs: their scenery, state, poses and what they block."""

    def __init__(self, town: Town, cfg: PedestrianConfig):
        self.cfg, self.town = cfg, town
        spec = town.spec
        self.curb = spec.road_half_width + 0.4  # where a walker waits, on the sidewalk's edge
        self.walk_d = spec.road_half_width + spec.sidewalk_width / 2
        by_road: dict[int, list[tuple[int, np.ndarray]]] = {}
        for lane in town.lanes.lanes:
            if not lane.is_junction:
                by_road.setdefault(lane.road, []).append((lane.index, lane.points))
        self.roads = [_Road(r.index, r.points, by_road.get(r.index, [])) for r in town.network.roads
                      if r.length > MIN_ROAD]
        self.actors: list[Any] = []

    # ------------------------------------------------------------------ scene
    def build(self, scene: Any) -> None:
        """The zebra crossings (one merged static mesh) and one kinematic figure per walker (a
        single mesh of legs, body and head in its colour)."""
        hw = self.town.spec.road_half_width
        stripes = MeshBuilder()
        for road in self.roads:
            p, t = road.frame(road.crossing)
            n, yaw = np.array([-t[1], t[0]]), math.atan2(t[1], t[0])
            for d in np.arange(-hw + 0.5, hw - 0.2, 1.0):
                c = p + d * n
                stripes.box(np.array([c[0], c[1], 0.02]), yaw, np.array([1.5, 0.25, 0.01]))
        mesh_actor(scene, stripes.build(), (0.95, 0.95, 0.95, 1.0), "town_marking_crosswalks")
        figure = MeshBuilder()
        for z, half in ((0.4, (0.12, 0.2, 0.4)), (0.85, (0.18, 0.25, 0.45)), (1.45, (0.12, 0.12, 0.14))):
            figure.box(np.array([0.0, 0.0, z]), 0.0, np.array(half))
        mesh = figure.build()
        for k in range(self.cfg.count):
            self.actors.append(mesh_actor(scene, mesh, (*COLOURS[k % len(COLOURS)], 1.0), f"pedestrian_{k}",
                                          kinematic=True, pose=sapien.Pose([0.0, 0.0, HIDDEN_Z])))

    def bind(self, num_envs: int, device: torch.device | str) -> None:
        B, P = num_envs, self.cfg.count
        self.device = torch.device(device)
        self.road = np.zeros((B, P), dtype=np.int64)  # index into self.roads
        self.u, self.d, self.target_u, self.target_d = (np.zeros((B, P)) for _ in range(4))
        self.phase = np.zeros((B, P), dtype=np.int64)
        self.speed, self.wait = np.ones((B, P)), np.zeros((B, P))
        self.standing_xy = np.zeros((B, P, 2))
        self.blocks: list[list[list[tuple[int, float]]]] = [[[] for _ in range(P)] for _ in range(B)]
        self.rngs = [np.random.default_rng(0) for _ in range(B)]

    # ------------------------------------------------------------------ behaviour
    def reset(self, env_idx: torch.Tensor, rng: np.random.Generator) -> None:
        for e in env_idx.tolist():
            self.rngs[e] = np.random.default_rng(int(rng.integers(2**31)))
            for k in range(self.cfg.count):
                r = self.rngs[e]
                self.road[e, k] = int(r.integers(len(self.roads))) if self.roads else 0
                road = self.roads[self.road[e, k]] if self.roads else None
                self.u[e, k] = float(r.uniform(8.0, road.length - 8.0)) if road else 0.0
                self.d[e, k] = self.walk_d * (1 if r.random() < 0.5 else -1)
                self.speed[e, k] = float(r.uniform(*self.cfg.speed))
                self._new_trip(e, k)

    def place_standing(self, e: int, k: int, xy: np.ndarray) -> None:
        """Put walker ``k`` of env ``e`` at ``xy``, standing there on the road (a scripted scenario,
        e.g. someone stepping out in front of a car); it stays until the next reset."""
        self.phase[e, k], self.standing_xy[e, k], self.blocks[e][k] = STAND, np.asarray(xy, dtype=float), []

    def _new_trip(self, e: int, k: int) -> None:
        """Walk to the crossing (or, jaywalking, to a random spot) on this side of the road."""
        if not self.roads:
            return
        r, road = self.rngs[e], self.roads[self.road[e, k]]
        jay = r.random() < self.cfg.jaywalk_probability
        self.target_u[e, k] = float(r.uniform(10.0, road.length - 10.0)) if jay else road.crossing
        self.phase[e, k], self.blocks[e][k] = WALK, []

    def step(self, dt: float, vehicles_xy: np.ndarray, vehicles_v: np.ndarray, vehicles_yaw: np.ndarray) -> None:
        """Advance every walker; ``vehicles_*`` (B, V): every car (NPCs and the ego) for gap acceptance."""
        for e in range(self.road.shape[0]):
            for k in range(self.cfg.count if self.roads else 0):
                self._step_one(e, k, dt, vehicles_xy[e], vehicles_v[e], vehicles_yaw[e])

    def _step_one(self, e: int, k: int, dt: float, cars_xy: np.ndarray, cars_v: np.ndarray,
                  cars_yaw: np.ndarray) -> None:
        road, ph, v = self.roads[self.road[e, k]], self.phase[e, k], self.speed[e, k] * dt
        if ph == STAND:
            return
        side = np.sign(self.d[e, k]) or 1.0
        if ph in (WALK, LEAVE):
            du = self.target_u[e, k] - self.u[e, k]
            self.u[e, k] += np.clip(du, -v, v)
            self.d[e, k] += np.clip(side * self.walk_d - self.d[e, k], -v, v)
            if abs(du) <= v and ph == WALK:
                self.phase[e, k], self.wait[e, k] = WAIT, 0.0
            elif abs(du) <= v:  # walked on: turn round and head back for a crossing
                self._new_trip(e, k)
        elif ph == WAIT:
            self.d[e, k] += np.clip(side * self.curb - self.d[e, k], -v, v)
            self.wait[e, k] += dt
            crossing_time = 2 * self.curb / self.speed[e, k]
            if self.wait[e, k] >= self.cfg.min_wait_s and self._gap_ok(road, e, k, crossing_time, cars_xy, cars_v,
                                                                       cars_yaw):
                self.phase[e, k], self.target_d[e, k] = CROSS, -side * self.curb
                self.blocks[e][k] = road.lane_positions(road.xy(self.u[e, k], 0.0))
        elif ph == CROSS:
            dd = self.target_d[e, k] - self.d[e, k]
            self.d[e, k] += np.clip(dd, -v, v)
            if abs(dd) <= v:
                r = self.rngs[e]
                self.blocks[e][k] = []
                self.phase[e, k] = LEAVE
                self.target_u[e, k] = float(np.clip(self.u[e, k] + r.choice([-1, 1]) * r.uniform(10, 40), 5.0,
                                                    road.length - 5.0))

    def _gap_ok(self, road: _Road, e: int, k: int, crossing_time: float, cars_xy: np.ndarray, cars_v: np.ndarray,
                cars_yaw: np.ndarray) -> bool:
        """No car within 8 m of the spot, nor one heading for it that would arrive while crossing."""
        spot = road.xy(self.u[e, k], 0.0)
        rel = spot[None] - cars_xy
        heading = np.stack([np.cos(cars_yaw), np.sin(cars_yaw)], -1)
        along = (rel * heading).sum(1)
        across = np.abs(rel[:, 0] * heading[:, 1] - rel[:, 1] * heading[:, 0])
        near = np.linalg.norm(rel, axis=1) < 8.0
        coming = (along > 0) & (across < self.town.spec.road_half_width + 2.0) & \
            (along < np.maximum(cars_v, 0.5) * (crossing_time + self.cfg.gap_s))
        return not bool((near | coming).any())

    # ------------------------------------------------------------------ queries
    def poses(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """xy (B, P, 2), yaw (B, P) facing the way they walk, and on-road flags (B, P)."""
        B, P = self.road.shape
        xy, yaw = np.zeros((B, P, 2)), np.zeros((B, P))
        for e in range(B):
            for k in range(P if self.roads else 0):
                road = self.roads[self.road[e, k]]
                if self.phase[e, k] == STAND:
                    xy[e, k] = self.standing_xy[e, k]
                    continue
                xy[e, k] = road.xy(self.u[e, k], self.d[e, k])
                _, t = road.frame(self.u[e, k])
                across = self.phase[e, k] in (WAIT, CROSS)
                to_go = self.target_d[e, k] - self.d[e, k] if across else self.target_u[e, k] - self.u[e, k]
                sign = np.sign(to_go)
                base = math.atan2(t[1], t[0]) + (math.pi / 2 if across else 0.0)
                yaw[e, k] = base + (math.pi if sign < 0 else 0.0)
        on_road = (np.abs(self.d) < self.town.spec.road_half_width + 0.2) | (self.phase == STAND)
        return xy, yaw, on_road

    def obstacles(self) -> torch.Tensor:
        """(B, K, 2) (lane, arc length) of every walker on the road, on each lane of its road
        (lane −1: padding)."""
        rows = [[b for blocks in env for b in blocks] for env in self.blocks]
        K = max(1, max(len(r) for r in rows))
        out = torch.full((len(rows), K, 2), -1.0, device=self.device)
        for e, r in enumerate(rows):
            if r:
                out[e, :len(r)] = torch.tensor(r, dtype=torch.float32, device=self.device)
        return out

    def apply_poses(self, cpu_sim: bool, xy: np.ndarray, yaw: np.ndarray) -> None:
        """Move the figures to ``xy``, ``yaw`` (B, P) (from :meth:`poses`)."""
        for k, actor in enumerate(self.actors):
            if cpu_sim:
                ms.set_cpu_pose(actor, sapien.Pose([float(xy[0, k, 0]), float(xy[0, k, 1]), 0.0], _quat(yaw[0, k])))
            else:
                from mani_skill.utils.structs import Pose

                p = torch.zeros(len(xy), 3)
                p[:, :2] = torch.as_tensor(xy[:, k], dtype=torch.float32)
                q = torch.as_tensor(np.stack([_quat(a) for a in yaw[:, k]]), dtype=torch.float32)
                actor.set_pose(Pose.create_from_pq(p=p, q=q))


def _quat(yaw: float) -> list[float]:
    return [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
