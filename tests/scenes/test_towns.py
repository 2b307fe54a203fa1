"""Presets and random towns: determinism, lane-graph invariants, starts and routes, scenery."""
import subprocess
import sys

import numpy as np
import pytest

from scenes import PRESETS, build_town, load_town, random_spec, split_seeds
from scenes.scenery import OBSTACLE_KINDS

DIGEST_SNIPPET = "from scenes import load_town; print(' '.join(load_town(n).digest() for n in {!r}))"


@pytest.fixture(scope="module", params=PRESETS)
def town(request):
    return load_town(request.param)


@pytest.mark.slow
def test_same_spec_same_town_across_processes():
    names = ("Town02", "random:5")
    out = subprocess.run([sys.executable, "-c", DIGEST_SNIPPET.format(names)], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == [load_town(n).digest() for n in names]


@pytest.mark.slow
def test_different_seeds_different_towns():
    spec = load_town("Town02").spec
    assert build_town(spec.replace(seed=11)).digest() != build_town(spec.replace(seed=12)).digest()
    assert load_town("random:1").digest() != load_town("random:2").digest()


def test_presets_have_distinct_topology():
    towns = [load_town(n) for n in PRESETS]
    signatures = {(t.spec.topology, t.spec.blocks, t.spec.lanes_per_direction, t.spec.curve_amplitude > 0,
                   len(t.network.nodes)) for t in towns}
    assert len(signatures) == 4
    degrees = [sorted({t.network.degree(n) for n in range(len(t.network.nodes))}) for t in towns]
    assert 4 in degrees[0] and 3 in degrees[0]  # Town01 has X- and T-junctions
    assert any(l.left >= 0 for l in towns[2].lanes.lanes)  # Town03 is multi-lane


def test_lanes_strongly_connected(town):
    graph = town.lanes
    everything = set(range(len(graph)))
    for lane in range(len(graph)):
        assert graph.reachable(lane) == everything, f"{town.name}: lane {lane} cannot reach every lane"
    # lane links are consistent both ways
    for l in graph.lanes:
        for s in l.successors:
            assert l.index in graph.lanes[s].predecessors
            assert np.linalg.norm(l.points[-1] - graph.lanes[s].points[0]) < 1e-9


def test_no_zero_length_lane(town):
    assert min(l.length for l in town.lanes.lanes) > 1.0


def test_lateral_and_heading_error(town):
    graph = town.lanes
    rng = np.random.default_rng(0)
    road_lanes = [l for l in graph.lanes if not l.is_junction]
    picks = [road_lanes[i] for i in rng.choice(len(road_lanes), 20, replace=False)]
    xy, yaw, normal = [], [], []
    for lane in picks:
        p, h = graph.pose_at(lane.index, rng.uniform(0.3, 0.7) * lane.length)
        xy.append(p)
        yaw.append(h)
        normal.append([-np.sin(h), np.cos(h)])
    xy, yaw, normal = map(np.asarray, (xy, yaw, normal))
    ids = np.array([l.index for l in picks])

    q = graph.locate(xy, yaw)
    assert np.array_equal(q.lane, ids)
    np.testing.assert_allclose(q.lateral, 0.0, atol=1e-6)
    np.testing.assert_allclose(q.heading_error, 0.0, atol=1e-6)

    for shift in (0.8, -1.1):
        q = graph.locate(xy + shift * normal, yaw)
        assert np.array_equal(q.lane, ids)
        np.testing.assert_allclose(q.lateral, shift, atol=1e-3 if town.spec.curve_amplitude == 0 else 2e-2)

    q = graph.locate(xy, yaw + 0.3)
    assert np.array_equal(q.lane, ids)
    np.testing.assert_allclose(q.heading_error, 0.3, atol=5e-3 if town.spec.curve_amplitude else 1e-6)


def test_starts_have_long_continuous_routes_with_a_junction_turn(town):
    assert [s.name for s in town.starts] == ["Start 1", "Start 2", "Start 3", "Start 4"]
    assert len({town.lanes.lanes[s.lane].road for s in town.starts}) == 4
    for s in town.starts:
        r = s.route
        assert r.length >= 300.0
        assert r.max_gap() < 0.05
        steps = np.linalg.norm(np.diff(r.points, axis=0), axis=1)
        assert steps.max() < 3.0 and steps.min() > 0.0  # a continuous polyline, no jumps
        assert any(t in ("left", "right") for t in r.turns())
        np.testing.assert_allclose(r.points[0], s.position, atol=1e-9)
        s_along, lat = r.project(r.point_at(np.array([50.0, 150.0])))
        np.testing.assert_allclose(s_along, [50.0, 150.0], atol=1e-6)
        np.testing.assert_allclose(lat, 0.0, atol=1e-6)


def test_plan_route_between_lanes(town):
    graph = town.lanes
    a, b = town.starts[0].lane, town.starts[1].lane
    seq = graph.plan_route(a, b, lane_changes=True)
    assert seq[0] == a and seq[-1] == b
    for u, v in zip(seq[:-1], seq[1:]):
        assert v in graph.neighbours(u, lane_changes=True)


def test_scenery_is_lean_and_complete(town):
    counts = town.triangle_counts()
    for needed in ("ground", "road", "sidewalk", "curb", "marking_yellow", "tree_crown", "pole"):
        assert counts.get(needed, 0) > 0, needed
    assert sum(v for k, v in counts.items() if k.startswith("building_")) > 0
    assert len({k for k in counts if k.startswith("building_")}) >= 3  # varied colours
    assert sum(counts.values()) < 40_000
    assert len(town.meshes) <= 24  # merged per material
    kinds = set(town.obstacles.kind.tolist())
    assert {OBSTACLE_KINDS.index(k) for k in ("building", "tree", "pole", "parked_car")} <= kinds
    if town.spec.lanes_per_direction > 1:
        assert counts["marking_white"] > 0


def test_obstacles_stay_off_the_lanes(town):
    q = town.lanes.locate(town.obstacles.center[:, :2])
    lane_half = town.lanes.lane_width[q.lane] / 2
    assert np.all(q.distance > lane_half), "an obstacle centre lies inside a lane"


@pytest.mark.parametrize("seed", split_seeds("train", 1) + [pytest.param(s, marks=pytest.mark.slow)
                                  for s in split_seeds("train", 3)[1:] + split_seeds("test", 2)])
def test_random_towns_build(seed):
    town = load_town(f"random:{seed}")
    assert len(town.starts) == 4 and town.spec == random_spec(seed)
    assert town.lanes.reachable(0) == set(range(len(town.lanes)))
