"""Signalised junctions (``world.traffic_lights``): phases per approach, stop lines, signal heads.

A signalised junction runs a fixed two-group cycle: the approaches of one axis (east-west,
then north-south) get green, amber, then an all-red clearance while the other axis waits.
Every junction's cycle starts at its own random offset per episode. The stop line of an
approach is 1 m before the lane's end (where NPCs already wait for a held junction).

- NPCs (``Traffic.step(signals=...)``) stop at the line for red, and for amber when they can
  stop comfortably (the IDM decelerations); a car too close to stop on amber goes on.
- The ego: the colour of its approach and the distance to its stop line are in ``info``;
  entering the junction from an approach showing red is a red-light infraction (CARLA's
  driving-score penalty 0.70 each).
- Seen by the sensors: a white stop line across each approach lane and a signal head on a pole
  at the far right corner of the junction (where the stopped driver sees it ahead), whose lamps
  (0.5 m, larger than real ones, to show at 64 px) light in the phase's colour. Off by default.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import sapien
import torch

from drivesim.roads.lane_tensors import LaneTensors
from drivesim.maniskill_adapter import actor_entities
from drivesim.town_builder import mesh_actor
from scenes.configtools import require
from scenes.mesh import MeshBuilder
from scenes.town import Town

NONE, GREEN, AMBER, RED = -1, 0, 1, 2
COLOUR_NAMES = {NONE: "none", GREEN: "green", AMBER: "amber", RED: "red"}
STOP_LINE_OFFSET = 1.0  # m before the end of the approach lane
PENALTY_RED_LIGHT = 0.70
JUNCTIONS = ("x", "all")
#: lamp colours, top to bottom: lit RGB
LAMPS = ((1.0, 0.12, 0.08), (1.0, 0.72, 0.05), (0.15, 1.0, 0.35))
LAMP_OFF = 0.12  # an unlit lamp's brightness relative to its lit colour
POLE_HEIGHT = 3.3


@dataclass
class TrafficLightConfig:
    """``junctions``: ``x`` signals the four-way junctions, ``all`` every junction. Timings in
    seconds; the cycle is 2 x (green + amber + all_red)."""

    enabled: bool = False
    junctions: str = "x"
    green_s: float = 10.0
    amber_s: float = 3.0
    all_red_s: float = 1.0
    random_offsets: bool = True

    def validate(self, prefix: str) -> None:
        require(self.junctions in JUNCTIONS, f"{prefix}.junctions",
                f"must be one of {JUNCTIONS}, got {self.junctions!r}")
        for key in ("green_s", "amber_s"):
            value = getattr(self, key)
            require(0.5 <= value <= 300.0, f"{prefix}.{key}", f"must be in [0.5, 300], got {value}")
        require(0.0 <= self.all_red_s <= 60.0, f"{prefix}.all_red_s", f"must be in [0, 60], got {self.all_red_s}")

    @property
    def cycle_s(self) -> float:
        return 2.0 * (self.green_s + self.amber_s + self.all_red_s)


@dataclass(frozen=True)
class Approach:
    """The lanes of one road direction entering a signalised junction, and where its head stands."""

    junction: int  # index into the signalised junctions
    group: int  # 0: east-west, 1: north-south
    lanes: tuple[int, ...]
    head_xy: tuple[float, float]
    head_yaw: float  # the direction the lamps face (towards the approaching traffic)


def _end_heading(points: np.ndarray) -> float:
    d = points[-1] - points[-2]
    return math.atan2(d[1], d[0])


def signal_approaches(town: Town, cfg: TrafficLightConfig) -> tuple[list[int], list[Approach]]:
    """The signalised junction nodes and their approaches (lanes grouped by road direction)."""
    graph, spec = town.lanes, town.spec
    min_degree = 4 if cfg.junctions == "x" else 3
    nodes = [n for n in range(len(town.network.nodes)) if town.network.degree(n) >= min_degree]
    index = {n: j for j, n in enumerate(nodes)}
    by_direction: dict[tuple[int, int], list[int]] = {}
    for lane in graph.lanes:
        if lane.is_junction:
            continue
        ahead = {graph.lanes[s].node for s in lane.successors if graph.lanes[s].is_junction}
        node = next((n for n in ahead if n in index), None)
        if node is None:
            continue
        bucket = int(round(_end_heading(lane.points) / (math.pi / 2))) % 4
        by_direction.setdefault((node, bucket), []).append(lane.index)
    approaches = []
    across = 2.0 * spec.road_half_width + 1.0  # the crossing road's width, and a little
    for (node, bucket), lanes in sorted(by_direction.items()):
        rightmost = next((l for l in lanes if graph.lanes[l].right < 0), lanes[0])
        end = graph.lanes[rightmost].points[-1]
        yaw = _end_heading(graph.lanes[rightmost].points)
        forward, right = np.array([math.cos(yaw), math.sin(yaw)]), np.array([math.sin(yaw), -math.cos(yaw)])
        head = end + across * forward + (spec.lane_width / 2 + spec.shoulder_width + 0.8) * right
        approaches.append(Approach(index[node], bucket % 2, tuple(sorted(lanes)), (float(head[0]), float(head[1])),
                                   yaw + math.pi))
    return nodes, approaches


class TrafficLights:
    """The phases of the signalised junctions of ``num_envs`` envs, their heads and the ego's
    red-light infractions."""

    def __init__(self, town: Town, cfg: TrafficLightConfig):
        self.cfg, self.town = cfg, town
        self.nodes, self.approaches = signal_approaches(town, cfg)
        self.heads: list[Any] = []  # the lit lamp of each approach

    # ------------------------------------------------------------------ scene
    def build(self, scene: Any) -> None:
        """The stop lines, poles, housings and unlit lamps as a few merged static meshes, and per
        head one lit lamp that moves to the slot of the phase's colour (visual only)."""
        graph, spec = self.town.lanes, self.town.spec
        lines, poles, housings = MeshBuilder(), MeshBuilder(), MeshBuilder()
        unlit = [MeshBuilder() for _ in LAMPS]
        for a in self.approaches:
            for lane in a.lanes:
                pts = graph.lanes[lane].points
                yaw = _end_heading(pts)
                xy = pts[-1] - STOP_LINE_OFFSET * np.array([math.cos(yaw), math.sin(yaw)])
                lines.box(np.array([xy[0], xy[1], 0.02]), yaw, np.array([0.2, spec.lane_width / 2, 0.01]))
            poles.box(self._at(a, 0.0, POLE_HEIGHT / 2), a.head_yaw, np.array([0.08, 0.08, POLE_HEIGHT / 2]))
            housings.box(self._at(a, 0.0, POLE_HEIGHT + 0.85), a.head_yaw, np.array([0.2, 0.38, 0.9]))
            for i in range(len(LAMPS)):
                unlit[i].box(self._at(a, 0.21, _lamp_z(i)), a.head_yaw, np.array([0.02, 0.26, 0.26]))
        mesh_actor(scene, lines.build(), (0.95, 0.95, 0.95, 1.0), "town_marking_stop_lines")
        mesh_actor(scene, poles.build(), (0.25, 0.25, 0.25, 1.0), "traffic_light_poles")
        mesh_actor(scene, housings.build(), (0.08, 0.08, 0.08, 1.0), "traffic_light_housings")
        for i, rgb in enumerate(LAMPS):
            mesh_actor(scene, unlit[i].build(), (*(LAMP_OFF * c for c in rgb), 1.0), f"traffic_light_unlit_{i}")
        lamp = MeshBuilder()
        lamp.box(np.zeros(3), 0.0, np.array([0.02, 0.26, 0.26]))
        for k in range(len(self.approaches)):
            self.heads.append(mesh_actor(scene, lamp.build(), (1.0, 1.0, 1.0, 1.0), f"traffic_light_lamp_{k}",
                                         kinematic=True, pose=sapien.Pose([0.0, 0.0, -50.0])))

    @staticmethod
    def _at(a: Approach, forward: float, z: float) -> np.ndarray:
        """A point ``forward`` metres in front of head ``a``'s pole, ``z`` high."""
        x, y = a.head_xy
        return np.array([x + forward * math.cos(a.head_yaw), y + forward * math.sin(a.head_yaw), z])

    def bind(self, lanes: LaneTensors, num_envs: int, device: torch.device | str) -> None:
        """The batched state, once the lane tensors exist."""
        self.lanes, self.device = lanes, torch.device(device)
        L, J = len(lanes.length), len(self.nodes)
        self.lane_junction = torch.full((L,), -1, dtype=torch.long, device=self.device)
        self.lane_group = torch.zeros(L, dtype=torch.long, device=self.device)
        for a in self.approaches:
            idx = torch.tensor(a.lanes, dtype=torch.long, device=self.device)
            self.lane_junction[idx], self.lane_group[idx] = a.junction, a.group
        self.head_lane = torch.tensor([a.lanes[0] for a in self.approaches], dtype=torch.long, device=self.device)
        self.time = torch.zeros(num_envs, device=self.device)
        self.offset = torch.zeros(num_envs, J, device=self.device)
        self.last_lane = torch.full((num_envs,), -1, dtype=torch.long, device=self.device)
        self._painted = np.full((num_envs, len(self.approaches)), -2, dtype=np.int64)
        self._colours: torch.Tensor | None = None  # this step's, shared by the traffic, the ego and the lamps

    # ------------------------------------------------------------------ phases
    def reset(self, env_idx: torch.Tensor, rng: np.random.Generator) -> None:
        env_idx = env_idx.to(self.device)
        self.time[env_idx] = 0.0
        if self.cfg.random_offsets and self.nodes:
            offsets = rng.uniform(0.0, self.cfg.cycle_s, size=(len(env_idx), len(self.nodes)))
            self.offset[env_idx] = torch.as_tensor(offsets, dtype=torch.float32, device=self.device)
        self.last_lane[env_idx] = -1
        self._colours = None

    def step(self, dt: float) -> None:
        self.time += dt
        self._colours = None

    def colours(self) -> torch.Tensor:
        """(B, L) the colour each lane's signal shows (``NONE`` for lanes without one)."""
        if self._colours is None or not torch.equal(self._colours_at, self.time):  # time set from outside too
            self._colours, self._colours_at = self._compute_colours(), self.time.clone()
        return self._colours

    def _compute_colours(self) -> torch.Tensor:
        cfg = self.cfg
        tau = self.time[:, None] + self.offset  # (B, J)
        if tau.shape[1] == 0:
            return torch.full((len(self.time), len(self.lane_junction)), NONE, dtype=torch.long, device=self.device)
        tau = tau[:, self.lane_junction.clamp_min(0)] - self.lane_group[None] * (cfg.cycle_s / 2)
        tau = torch.remainder(tau, cfg.cycle_s)
        colour = torch.where(tau < cfg.green_s, GREEN, torch.where(tau < cfg.green_s + cfg.amber_s, AMBER, RED))
        return torch.where(self.lane_junction[None] >= 0, colour, torch.full_like(colour, NONE))

    # ------------------------------------------------------------------ the ego
    def ego_lights(self, lane: torch.Tensor, s: torch.Tensor, front: float) -> tuple[torch.Tensor, torch.Tensor]:
        """The colour of the ego's approach (B,) and the distance from its front bumper to the
        stop line (B,; 1e3 where its lane has no signal). ``s``: the ego's centre along ``lane``."""
        colour = torch.gather(self.colours(), 1, lane[:, None])[:, 0]
        gap = self.lanes.length[lane] - STOP_LINE_OFFSET - s - front
        return colour, torch.where(colour != NONE, gap, torch.full_like(gap, 1e3))

    def red_ahead(self, lane: torch.Tensor, s: torch.Tensor, front: float, within: float) -> torch.Tensor:
        """(B,) whether the ego's approach shows red or amber with its stop line less than ``within``
        metres ahead of the front bumper (or just behind it)."""
        colour, line = self.ego_lights(lane, s, front)
        return ((colour == RED) | (colour == AMBER)) & (line > -1.0) & (line < within)

    def stop_ahead(self, lane: torch.Tensor, s: torch.Tensor, speed: torch.Tensor, front: float, gap: torch.Tensor,
                   v_lead: torch.Tensor, brake: float = 3.0) -> tuple[torch.Tensor, torch.Tensor]:
        """The expert's leader (gap, speed) with a red light, or an amber one it can stop for at
        ``brake`` m/s², as a standing car at the stop line."""
        colour, line = self.ego_lights(lane, s, front)
        can_stop = line > speed ** 2 / (2 * brake)
        stop = ((colour == RED) | ((colour == AMBER) & can_stop)) & (line > -1.0) & (line < gap)
        return torch.where(stop, line, gap), torch.where(stop, torch.zeros_like(v_lead), v_lead)

    def ran_red(self, lane: torch.Tensor, first: torch.Tensor | None = None) -> torch.Tensor:
        """(B,) whether the ego entered a junction from an approach showing red since the last call."""
        L = self.lanes
        prev = self.last_lane
        colour_prev = torch.gather(self.colours(), 1, prev.clamp_min(0)[:, None])[:, 0]
        ran = (prev >= 0) & L.is_junction[lane] & (L.pred[lane] == prev) & (colour_prev == RED)
        self.last_lane = lane.clone()
        if first is not None:
            ran[first] = False
        return ran

    # ------------------------------------------------------------------ the heads' lamps
    def paint(self) -> None:
        """Move each head's lit lamp to the slot of its colour, in that colour (heads that changed)."""
        if not self.heads:
            return
        now = self.colours()[:, self.head_lane].cpu().numpy()
        for env, k in np.argwhere(now != self._painted):
            slot = (RED, AMBER, GREEN).index(int(now[env, k]))
            entities = actor_entities(self.heads[k])
            entity = entities[env] if env < len(entities) else entities[0]
            a = self.approaches[k]
            entity.pose = _pose(self._at(a, 0.235, 0.0)[:2], _lamp_z(slot), a.head_yaw)
            for comp in entity.components:
                for shape in getattr(comp, "render_shapes", ()):
                    for part in shape.parts:
                        part.material.base_color = [*LAMPS[slot], 1.0]
                        part.material.emission = [*LAMPS[slot], 1.0]
        self._painted = now


def _lamp_z(slot: int) -> float:
    """Height of a lamp's centre: red on top, then amber, then green."""
    return POLE_HEIGHT + 1.43 - 0.58 * slot


def _pose(xy: np.ndarray, z: float, yaw: float) -> sapien.Pose:
    return sapien.Pose([float(xy[0]), float(xy[1]), z], [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])
