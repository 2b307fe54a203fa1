"""`Town`: a town as data, generated deterministically from a `TownSpec`."""
from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np

from scenes.lane_graph import LaneGraph, Route
from scenes.lanes import build_lanes
from scenes.road_network import RoadNetwork, build_network
from scenes.scenery import MATERIALS, Obstacles, build_scenery
from scenes.mesh import Mesh
from scenes.spec import TownSpec

MIN_ROUTE_LENGTH = 300.0
MAX_ROUTE_LENGTH = 900.0
START_NAMES = ("Start 1", "Start 2", "Start 3", "Start 4")


@dataclass
class Start:
    """A named spawn point: pose on a lane and the route the agent is given from it."""

    name: str
    lane: int
    s: float
    position: np.ndarray  # (2,)
    yaw: float
    route: Route


@dataclass
class Town:
    spec: TownSpec
    network: RoadNetwork
    lanes: LaneGraph
    meshes: dict[str, Mesh]
    materials: dict[str, tuple[float, float, float, float]]
    obstacles: Obstacles
    starts: list[Start]
    bounds: np.ndarray  # [[xmin, ymin], [xmax, ymax]] of the road network

    @property
    def name(self) -> str:
        return self.spec.name

    def start(self, which: int | str) -> Start:
        """A start by number (1-4) or name ("Start 2")."""
        if isinstance(which, str):
            for s in self.starts:
                if s.name.lower() == which.lower():
                    return s
            raise ValueError(f"town {self.name}: no start named {which!r}; have {[s.name for s in self.starts]}")
        if not 1 <= int(which) <= len(self.starts):
            raise ValueError(f"town {self.name}: start must be 1..{len(self.starts)}, got {which}")
        return self.starts[int(which) - 1]

    def triangle_counts(self) -> dict[str, int]:
        return {name: m.triangles for name, m in self.meshes.items()}

    def digest(self) -> str:
        """SHA-256 of the lane graph, meshes, obstacles and starts: equal iff the towns are identical."""
        h = hashlib.sha256()
        for arr in self.lanes.digest_arrays():
            h.update(np.ascontiguousarray(arr).tobytes())
        for name in sorted(self.meshes):
            h.update(name.encode())
            h.update(self.meshes[name].vertices.tobytes())
            h.update(self.meshes[name].faces.tobytes())
        for arr in (self.obstacles.center, self.obstacles.half, self.obstacles.yaw, self.obstacles.kind):
            h.update(np.ascontiguousarray(arr).tobytes())
        for s in self.starts:
            h.update(np.asarray([s.lane, s.s, *s.position, s.yaw, *s.route.lanes], dtype=np.float64).tobytes())
        return h.hexdigest()


def build_town(spec: TownSpec) -> Town:
    """Generate the town of ``spec`` (its seed included). Pure function of the spec."""
    # Independent streams per stage, so changing e.g. tree spacing never moves the buildings.
    seeds = np.random.SeedSequence(spec.seed).spawn(3)
    net_rng, scenery_rng, start_rng = (np.random.Generator(np.random.PCG64(s)) for s in seeds)
    net = build_network(spec, net_rng)
    lanes, road_lanes = build_lanes(net, spec)
    meshes, obstacles, bounds = build_scenery(net, road_lanes, spec, scenery_rng)
    starts = _choose_starts(lanes, start_rng, spec)
    return Town(spec=spec, network=net, lanes=lanes, meshes=meshes, materials=dict(MATERIALS),
                obstacles=obstacles, starts=starts, bounds=bounds)


def build_lane_graph(spec: TownSpec) -> LaneGraph:
    """The lane graph of ``spec``'s town alone (no scenery): the same graph as `build_town`'s, in
    a fraction of its time, for what needs only the roads (a route's fingerprint)."""
    net_rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(spec.seed).spawn(3)[0]))
    return build_lanes(build_network(spec, net_rng), spec)[0]


def seeded_route(graph: LaneGraph, route_seed: int, min_length: float, max_length: float) -> Start:
    """The `random_route` that ``route_seed`` names: the same route for the same town, whatever
    else an episode draws (a benchmark suite's fixed routes)."""
    return random_route(graph, np.random.default_rng([ROUTE_SEED_KEY, int(route_seed)]), min_length, max_length)


def _choose_starts(graph: LaneGraph, rng: np.random.Generator, spec: TownSpec) -> list[Start]:
    """Four starts on distinct roads, each with a route of >= 300 m through at least one
    junction turn (left or right at a junction of three or more roads)."""
    road_lanes = [l.index for l in graph.lanes if not l.is_junction]
    starts: list[Start] = []
    used_roads: set[int] = set()
    for lane_id in rng.permutation(road_lanes):
        lane = graph.lanes[int(lane_id)]
        if lane.road in used_roads:
            continue
        s0 = min(8.0, lane.length / 3)
        route = _route_from(graph, int(lane_id), s0, rng)
        if route is None:
            continue
        pos, yaw = graph.pose_at(int(lane_id), s0)
        starts.append(Start(name=START_NAMES[len(starts)], lane=int(lane_id), s=s0, position=pos, yaw=yaw, route=route))
        used_roads.add(lane.road)
        if len(starts) == len(START_NAMES):
            return starts
    raise ValueError(f"town {spec.name!r} (seed {spec.seed}): could not find {len(START_NAMES)} starts with "
                     f"routes of >= {MIN_ROUTE_LENGTH:.0f} m and a junction turn; make the town larger")


ROUTE_SEED_KEY = 0x5017E  # keeps seeded routes' streams apart from every other use of the seed


def random_route(graph: LaneGraph, rng: np.random.Generator, min_length: float = MIN_ROUTE_LENGTH,
                 max_length: float = MAX_ROUTE_LENGTH, tries: int = 50) -> Start:
    """A route between two random points of the town: a random spot on a road lane to a random
    road lane, the shortest lane path, of ``min_length`` to ``max_length`` metres (Navigate's)."""
    road_lanes = [l.index for l in graph.lanes if not l.is_junction and l.length > 12.0]
    for _ in range(tries):
        lane = int(rng.choice(road_lanes))
        s0 = float(rng.uniform(4.0, graph.lanes[lane].length - 4.0))
        route = _route_from(graph, lane, s0, rng, min_length, max_length, needs_turn=False)
        if route is not None:
            pos, yaw = graph.pose_at(lane, s0)
            return Start(name="random", lane=lane, s=s0, position=pos, yaw=yaw, route=route)
    raise ValueError(f"no route of {min_length:.0f}-{max_length:.0f} m found in {tries} tries")


def _route_from(graph: LaneGraph, lane: int, s0: float, rng: np.random.Generator,
                min_length: float = MIN_ROUTE_LENGTH, max_length: float = MAX_ROUTE_LENGTH,
                needs_turn: bool = True) -> Route | None:
    goals = [l.index for l in graph.lanes if not l.is_junction and l.index != lane]
    for goal in rng.permutation(goals)[:60]:
        try:
            seq = graph.plan_route(lane, int(goal))
        except ValueError:
            continue
        route = Route(seq, graph, start_s=s0)
        if not min_length <= route.length <= max_length:
            continue
        if needs_turn and not any(t in ("left", "right") for t in route.turns()):
            continue
        return route
    return None
