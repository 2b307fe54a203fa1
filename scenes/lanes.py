"""Derive the lane graph from the road network: road lanes per direction and junction connectors."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scenes.lane_graph import Lane, LaneGraph
from scenes.polyline import bezier_connector, headings, offset, resample, trim, wrap_angle
from scenes.road_network import RoadNetwork
from scenes.spec import TownSpec

LANE_SPACING = 2.0  # m between lane polyline vertices (queries are exact on each segment)
STRAIGHT_LIMIT = np.deg2rad(35.0)  # |turn angle| below this is "straight"
TURN_SPEED_LIMIT = 18.0 / 3.6  # m/s on turning connectors (about 3 m/s^2 lateral on a junction turn)


@dataclass
class RoadLanes:
    """The lanes of one road: ``forward[k]`` runs a→b, ``backward[k]`` b→a; k = 0 is the lane
    next to the centreline (leftmost in its direction). ``centre`` is the trimmed centreline."""

    forward: list[int]
    backward: list[int]
    centre: np.ndarray


def junction_radius(spec: TownSpec) -> float:
    """Distance from a junction centre to where its roads begin. Large enough that the
    sidewalks of two perpendicular roads do not overlap at the corner."""
    return spec.road_half_width + spec.sidewalk_width + 1.0


def build_lanes(net: RoadNetwork, spec: TownSpec) -> tuple[LaneGraph, list[RoadLanes]]:
    r = junction_radius(spec)
    n_lanes, w = spec.lanes_per_direction, spec.lane_width
    lanes: list[Lane] = []
    road_lanes: list[RoadLanes] = []
    ends_at: dict[int, list[int]] = {i: [] for i in range(len(net.nodes))}  # node -> incoming lanes
    starts_at: dict[int, list[int]] = {i: [] for i in range(len(net.nodes))}  # node -> outgoing lanes
    lane_rank: dict[int, int] = {}

    for road in net.roads:
        total = road.length
        if total < 2 * r + 5.0:
            raise ValueError(f"town spec: road {road.index} is {total:.1f} m long, too short for junctions of "
                             f"radius {r:.1f} m; increase 'block_size' or reduce 'lanes_per_direction'/'sidewalk_width'")
        centre = trim(road.points, r, total - r)
        entry = RoadLanes(forward=[], backward=[], centre=centre)
        for direction, (frm, to) in ((+1, (road.a, road.b)), (-1, (road.b, road.a))):
            base = centre if direction > 0 else centre[::-1]
            ids = []
            for k in range(n_lanes):
                pts = resample(offset(base, -(k + 0.5) * w), LANE_SPACING)
                lane = Lane(index=len(lanes), points=pts, width=w, speed_limit=spec.speed_limit, road=road.index)
                lanes.append(lane)
                ids.append(lane.index)
                lane_rank[lane.index] = k
                ends_at[to].append(lane.index)
                starts_at[frm].append(lane.index)
            for k, lid in enumerate(ids):
                lanes[lid].left = ids[k - 1] if k > 0 else -1
                lanes[lid].right = ids[k + 1] if k + 1 < n_lanes else -1
            (entry.forward if direction > 0 else entry.backward).extend(ids)
        road_lanes.append(entry)

    for node in range(len(net.nodes)):
        degree = net.degree(node)
        for lin in ends_at[node]:
            src = lanes[lin]
            h_in = headings(src.points)[-1]
            for lout in starts_at[node]:
                dst = lanes[lout]
                if dst.road == src.road:
                    continue  # no U-turns: every node has degree >= 2, so none are needed
                h_out = headings(dst.points)[0]
                delta = float(wrap_angle(h_out - h_in))
                kin, kout = lane_rank[lin], lane_rank[lout]
                if degree == 2:
                    turn = "bend"  # a corner of the road, not a junction
                    ok = kin == kout
                elif abs(delta) < STRAIGHT_LIMIT:
                    turn, ok = "straight", kin == kout
                elif delta > 0:
                    turn, ok = "left", kin == 0 and kout == 0
                else:
                    turn, ok = "right", kin == n_lanes - 1 and kout == n_lanes - 1
                if not ok:
                    continue
                pts = bezier_connector(src.points[-1], h_in, dst.points[0], h_out)
                limit = spec.speed_limit if turn in ("straight",) else min(spec.speed_limit, TURN_SPEED_LIMIT)
                conn = Lane(index=len(lanes), points=pts, width=w, speed_limit=limit, node=node, turn=turn)
                lanes.append(conn)
                src.successors.append(conn.index)
                conn.predecessors.append(src.index)
                conn.successors.append(dst.index)
                dst.predecessors.append(conn.index)
    return LaneGraph(lanes), road_lanes

