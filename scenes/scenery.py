"""Static scenery derived from the road network and lane graph.

Road surface, lane markings (solid yellow between directions, dashed white between lanes of
one direction), curbs and sidewalks, buildings, trees, street poles and parked cars, each
accumulated into one mesh per material. Solid objects are also returned as oriented boxes
(`Obstacles`) for the environment's geometric collision tests.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scenes.lanes import RoadLanes, junction_radius
from scenes.mesh import Mesh, MeshBuilder
from scenes.polyline import arc_length, interpolate, offset
from scenes.road_network import RoadNetwork
from scenes.spec import TownSpec

# RGBA base colours, one mesh per material.
BUILDING_COLOURS = [(0.72, 0.66, 0.58), (0.55, 0.36, 0.30), (0.80, 0.78, 0.74), (0.45, 0.50, 0.56),
                    (0.82, 0.72, 0.50), (0.60, 0.62, 0.55)]
CAR_COLOURS = [(0.70, 0.10, 0.10), (0.15, 0.25, 0.55), (0.85, 0.85, 0.85), (0.12, 0.12, 0.12)]
MATERIALS: dict[str, tuple[float, float, float, float]] = {
    "ground": (0.36, 0.42, 0.30, 1.0),
    "road": (0.11, 0.11, 0.12, 1.0),
    "sidewalk": (0.62, 0.60, 0.57, 1.0),
    "curb": (0.50, 0.49, 0.47, 1.0),
    "marking_white": (0.95, 0.95, 0.95, 1.0),
    "marking_yellow": (0.95, 0.75, 0.10, 1.0),
    "tree_trunk": (0.35, 0.25, 0.15, 1.0),
    "tree_crown": (0.20, 0.45, 0.18, 1.0),
    "pole": (0.30, 0.30, 0.32, 1.0),
    **{f"building_{i}": (*c, 1.0) for i, c in enumerate(BUILDING_COLOURS)},
    **{f"car_{i}": (*c, 1.0) for i, c in enumerate(CAR_COLOURS)},
}
OBSTACLE_KINDS = ("building", "parked_car", "tree", "pole")

Z_GROUND, Z_ROAD, Z_MARK = -0.03, 0.0, 0.012
MARK_WIDTH, DASH, GAP = 0.15, 3.0, 6.0
CAR_HALF = np.array([2.25, 0.95, 0.75])


@dataclass
class Obstacles:
    """Solid static objects as oriented boxes: centre (K, 3), half sizes (K, 3), yaw (K,), kind (K,)
    (an index into OBSTACLE_KINDS)."""

    center: np.ndarray
    half: np.ndarray
    yaw: np.ndarray
    kind: np.ndarray

    def __len__(self) -> int:
        return len(self.yaw)

    def of_kind(self, name: str) -> np.ndarray:
        return np.flatnonzero(self.kind == OBSTACLE_KINDS.index(name))


class _Boxes:
    def __init__(self) -> None:
        self.rows: list[tuple] = []

    def add(self, center, half, yaw, kind: str) -> None:
        self.rows.append((np.asarray(center, float), np.asarray(half, float), float(yaw), OBSTACLE_KINDS.index(kind)))

    def rect(self, i: int) -> np.ndarray:
        c, h, yaw, _ = self.rows[i]
        return _rect(c[:2], h[:2], yaw)

    def build(self) -> Obstacles:
        if not self.rows:
            z = np.zeros((0, 3))
            return Obstacles(z, z.copy(), np.zeros(0), np.zeros(0, dtype=np.int64))
        c, h, y, k = zip(*self.rows)
        return Obstacles(np.stack(c), np.stack(h), np.array(y), np.array(k, dtype=np.int64))


def build_scenery(net: RoadNetwork, road_lanes: list[RoadLanes], spec: TownSpec,
                  rng: np.random.Generator) -> tuple[dict[str, Mesh], Obstacles, np.ndarray]:
    """Meshes per material, obstacles, and the town's xy bounds [[xmin, ymin], [xmax, ymax]]."""
    mb = {name: MeshBuilder() for name in MATERIALS}
    boxes = _Boxes()
    hw = spec.road_half_width
    r = junction_radius(spec)

    bounds = np.stack([net.nodes.min(0), net.nodes.max(0)])
    for road in net.roads:
        bounds = np.stack([np.minimum(bounds[0], road.points.min(0)), np.maximum(bounds[1], road.points.max(0))])
    margin = 60.0
    lo, hi = bounds[0] - margin, bounds[1] + margin
    mb["ground"].polygon(np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]]), Z_GROUND)

    # Roads: surface, curbs, sidewalks, markings.
    for road, rl in zip(net.roads, road_lanes):
        c = rl.centre
        mb["road"].strip(offset(c, hw), offset(c, -hw), Z_ROAD)
        for side in (+1, -1):
            curb = offset(c, side * hw)
            outer = offset(c, side * (hw + spec.sidewalk_width))
            if side > 0:
                mb["sidewalk"].strip(outer, curb, spec.curb_height)
                mb["curb"].wall(curb, Z_ROAD, spec.curb_height)  # faces right: the road
            else:
                mb["sidewalk"].strip(curb, outer, spec.curb_height)
                mb["curb"].wall(curb[::-1], Z_ROAD, spec.curb_height)
        _marking(mb["marking_yellow"], c, 0.0, dashed=False)
        for k in range(1, spec.lanes_per_direction):
            for side in (+1, -1):
                _marking(mb["marking_white"], c, side * k * spec.lane_width, dashed=True)

    # Junctions: surface polygon and sidewalk corners between angularly adjacent roads.
    corners: list[np.ndarray] = []
    for node in range(len(net.nodes)):
        ends = _road_ends(net, road_lanes, node)
        if not ends:
            continue
        pts = []
        for i, (p, u) in enumerate(ends):
            n = np.array([-u[1], u[0]])
            pts += [p + hw * n, p - hw * n]
        for i in range(len(ends)):
            (pa, ua), (pb, ub) = ends[i], ends[(i + 1) % len(ends)]
            na, nb = np.array([-ua[1], ua[0]]), np.array([-ub[1], ub[0]])
            gap = (np.arctan2(ub[1], ub[0]) - np.arctan2(ua[1], ua[0])) % (2 * np.pi) or 2 * np.pi
            if gap > np.pi:  # reflex corner: fill the road out to where the two curb lines meet
                x = _line_intersection(pa + hw * na, ua, pb - hw * nb, ub)
                if x is not None:
                    pts.append(x)
            a_curb, a_out = pa + hw * na, pa + (hw + spec.sidewalk_width) * na
            b_curb, b_out = pb - hw * nb, pb - (hw + spec.sidewalk_width) * nb
            x = _line_intersection(a_out, ua, b_out, ub)
            poly = [a_curb, a_out] + ([x] if x is not None and np.linalg.norm(x - net.nodes[node]) < 3 * r else []) + [b_out, b_curb]
            poly = np.array(poly)
            if _signed_area(poly) < 0:
                poly = poly[::-1]
            mb["sidewalk"].polygon(poly, spec.curb_height)
            # the corner's curb faces the junction centre (wall() faces its right side)
            node_left = _signed_area(np.array([a_curb, b_curb, net.nodes[node]])) > 0
            mb["curb"].wall(np.stack([b_curb, a_curb] if node_left else [a_curb, b_curb]), Z_ROAD, spec.curb_height)
            corners.append(x if x is not None else 0.5 * (a_out + b_out))
        mb["road"].polygon(_convex_hull(np.array(pts)), Z_ROAD)

    _place_buildings(mb, boxes, net, road_lanes, spec, rng, bounds)
    _place_poles(mb, boxes, road_lanes, corners, spec)
    _place_trees(mb, boxes, road_lanes, spec, rng)
    _place_parked_cars(mb, boxes, road_lanes, spec, rng)

    meshes = {name: b.build() for name, b in mb.items()}
    meshes = {name: m for name, m in meshes.items() if m.triangles > 0}
    return meshes, boxes.build(), bounds


# ---------------------------------------------------------------------------- roads
def _marking(builder: MeshBuilder, centre: np.ndarray, lateral: float, dashed: bool) -> None:
    line = offset(centre, lateral)
    if not dashed:
        builder.strip(offset(line, MARK_WIDTH / 2), offset(line, -MARK_WIDTH / 2), Z_MARK)
        return
    total = arc_length(line)[-1]
    for s0 in np.arange(GAP / 2, total - DASH, DASH + GAP):
        seg = interpolate(line, np.linspace(s0, s0 + DASH, 2))
        builder.strip(offset(seg, MARK_WIDTH / 2), offset(seg, -MARK_WIDTH / 2), Z_MARK)


def _road_ends(net: RoadNetwork, road_lanes: list[RoadLanes], node: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """(end point, unit direction leaving the junction) of each road at a node, sorted CCW."""
    ends = []
    for road in net.roads:
        c = road_lanes[road.index].centre
        if road.a == node:
            p, q = c[0], c[1]
        elif road.b == node:
            p, q = c[-1], c[-2]
        else:
            continue
        u = (q - p) / np.linalg.norm(q - p)
        ends.append((p, u))
    ends.sort(key=lambda e: np.arctan2(e[1][1], e[1][0]))
    return ends


def _line_intersection(p: np.ndarray, u: np.ndarray, q: np.ndarray, v: np.ndarray) -> np.ndarray | None:
    """Intersection of lines p + t u and q + s v (None when parallel)."""
    m = np.array([[u[0], -v[0]], [u[1], -v[1]]])
    if abs(np.linalg.det(m)) < 1e-6:
        return None
    t, _ = np.linalg.solve(m, q - p)
    return p + t * u


def _signed_area(poly: np.ndarray) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _convex_hull(pts: np.ndarray) -> np.ndarray:
    """Andrew's monotone chain, counter-clockwise."""
    pts = np.unique(np.round(pts, 6), axis=0)
    pts = pts[np.lexsort((pts[:, 1], pts[:, 0]))]

    def half(points):
        out: list[np.ndarray] = []
        for p in points:
            while len(out) >= 2 and _cross2(out[-1] - out[-2], p - out[-2]) <= 0:
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


def _cross2(a: np.ndarray, b: np.ndarray) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def _rect(center_xy: np.ndarray, half_xy: np.ndarray, yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    local = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]]) * half_xy
    return local @ np.array([[c, s], [-s, c]]) + center_xy


def _rects_overlap(a: np.ndarray, b: np.ndarray) -> bool:
    """Separating-axis test for two convex quads."""
    for poly in (a, b):
        for i in range(4):
            e = poly[(i + 1) % 4] - poly[i]
            axis = np.array([-e[1], e[0]])
            pa, pb = a @ axis, b @ axis
            if pa.max() < pb.min() or pb.max() < pa.min():
                return False
    return True


def _min_dist_to_roads(points: np.ndarray, net: RoadNetwork, road_lanes: list[RoadLanes]) -> np.ndarray:
    """Distance of each point to the nearest road centreline (full, untrimmed) or junction."""
    best = np.full(len(points), np.inf)
    for road in net.roads:
        c = road.points
        a, b = c[:-1], c[1:]
        d = b - a
        L2 = np.maximum((d ** 2).sum(1), 1e-12)
        t = np.clip(np.einsum("psk,sk->ps", points[:, None] - a[None], d) / L2[None], 0, 1)
        foot = a[None] + t[..., None] * d[None]
        best = np.minimum(best, np.linalg.norm(points[:, None] - foot, axis=-1).min(1))
    return best


# ---------------------------------------------------------------------------- objects
def _sample_points(rect: np.ndarray) -> np.ndarray:
    mids = 0.5 * (rect + np.roll(rect, -1, axis=0))
    return np.vstack([rect, mids, rect.mean(0, keepdims=True)])


def _place_buildings(mb, boxes: _Boxes, net, road_lanes, spec: TownSpec, rng, bounds) -> None:
    hw, sw = spec.road_half_width, spec.sidewalk_width
    clearance = hw + sw + 0.8
    placed: list[np.ndarray] = []
    for rl in road_lanes:
        c = rl.centre
        total = arc_length(c)[-1]
        for side in (+1, -1):
            s = 2.0
            while s < total - 2.0:
                width = rng.uniform(10.0, 22.0)
                depth = rng.uniform(10.0, 20.0)
                setback = rng.uniform(0.5, 3.0)
                keep = rng.random() < spec.building_density
                height = rng.uniform(*spec.building_height)
                colour = int(rng.integers(len(BUILDING_COLOURS)))
                mid = s + width / 2
                if mid > total:
                    break
                p = interpolate(c, [mid])[0]
                n = _normal_at(c, mid)
                u = np.array([n[1], -n[0]])
                centre = p + side * n * (clearance + setback + depth / 2)
                yaw = float(np.arctan2(u[1], u[0]))
                rect = _rect(centre, np.array([width / 2, depth / 2]), yaw)
                s += width + rng.uniform(0.5, 4.0)
                if not keep:
                    continue
                if _min_dist_to_roads(_sample_points(rect), net, road_lanes).min() < clearance:
                    continue
                if any(_rects_overlap(rect, q) for q in placed):
                    continue
                placed.append(rect)
                half = np.array([width / 2, depth / 2, height / 2])
                mb[f"building_{colour}"].box(np.array([*centre, height / 2]), yaw, half)
                boxes.add([*centre, height / 2], half, yaw, "building")


def _normal_at(c: np.ndarray, s: float) -> np.ndarray:
    cum = arc_length(c)
    k = int(np.clip(np.searchsorted(cum, s) - 1, 0, len(c) - 2))
    d = c[k + 1] - c[k]
    d = d / np.linalg.norm(d)
    return np.array([-d[1], d[0]])


def _blocked(xy: np.ndarray, radius: float, boxes: _Boxes) -> bool:
    for i in range(len(boxes.rows)):
        rect = boxes.rect(i)
        lo, hi = rect.min(0) - radius, rect.max(0) + radius
        if np.all(xy >= lo) and np.all(xy <= hi):
            return True
    return False


def _place_poles(mb, boxes: _Boxes, road_lanes, corners: list[np.ndarray], spec: TownSpec) -> None:
    hw = spec.road_half_width
    spots = list(corners)
    if spec.pole_spacing > 0:
        for rl in road_lanes:
            c = rl.centre
            total = arc_length(c)[-1]
            for s in np.arange(spec.pole_spacing / 2, total, spec.pole_spacing):
                p, n = interpolate(c, [s])[0], _normal_at(c, s)
                spots.append(p + n * (hw + 0.5))
                spots.append(p - n * (hw + 0.5))
    half = np.array([0.12, 0.12, 3.0])
    for xy in spots:
        mb["pole"].box(np.array([*xy, half[2]]), 0.0, half)
        boxes.add([*xy, half[2]], half, 0.0, "pole")


def _place_trees(mb, boxes: _Boxes, road_lanes, spec: TownSpec, rng) -> None:
    if spec.tree_spacing <= 0:
        return
    hw, sw = spec.road_half_width, spec.sidewalk_width
    for rl in road_lanes:
        c = rl.centre
        total = arc_length(c)[-1]
        for side in (+1, -1):
            for s in np.arange(spec.tree_spacing / 2, total - 1.0, spec.tree_spacing):
                jitter = rng.uniform(-2.0, 2.0)
                p = interpolate(c, [s + jitter])[0]
                xy = p + side * _normal_at(c, s + jitter) * (hw + 0.6 * sw)
                if _blocked(xy, 0.8, boxes):
                    continue
                trunk_h = rng.uniform(2.0, 3.0)
                crown = rng.uniform(1.4, 2.2)
                mb["tree_trunk"].prism(xy, 0.18, spec.curb_height, trunk_h + 0.5)
                mb["tree_crown"].octahedron(np.array([*xy, trunk_h + crown]), crown, crown * 1.1)
                boxes.add([*xy, trunk_h / 2], [0.2, 0.2, trunk_h / 2], 0.0, "tree")


def _place_parked_cars(mb, boxes: _Boxes, road_lanes, spec: TownSpec, rng) -> None:
    """Cars stand on the parking shoulder (outside the lanes, inside the curb)."""
    if spec.shoulder_width < 2 * CAR_HALF[1] - 0.1 or spec.parked_car_density <= 0:
        return
    lat = spec.lanes_per_direction * spec.lane_width + spec.shoulder_width / 2
    for rl in road_lanes:
        c = rl.centre
        total = arc_length(c)[-1]
        for side in (+1, -1):
            for s in np.arange(6.0, total - 6.0, 7.0):
                if rng.random() >= spec.parked_car_density:
                    continue
                colour = int(rng.integers(len(CAR_COLOURS)))
                p, n = interpolate(c, [s])[0], _normal_at(c, s)
                xy = p + side * n * lat
                u = np.array([n[1], -n[0]]) * (-side)  # parked in the driving direction of that side
                yaw = float(np.arctan2(u[1], u[0]))
                body = np.array([CAR_HALF[0], CAR_HALF[1], 0.4])
                cabin = np.array([1.2, 0.85, 0.32])
                mb[f"car_{colour}"].box(np.array([*xy, 0.25 + body[2]]), yaw, body)
                mb[f"car_{colour}"].box(np.array([*(xy - 0.3 * u), 0.25 + 2 * body[2] + cabin[2]]), yaw, cabin)
                boxes.add([*xy, CAR_HALF[2]], CAR_HALF, yaw, "parked_car")
