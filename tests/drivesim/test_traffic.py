"""Traffic (IDM + junction right-of-way), lane/route tensors and box overlap, without rendering."""
import numpy as np
import pytest
import torch

from drivesim.roads.geometry import obb_overlap
from drivesim.roads.lane_tensors import LaneTensors
from drivesim.roads.route_tensors import RouteTensors
from drivesim.world.traffic import Traffic, TrafficConfig
from scenes import load_town

HALF = torch.tensor([2.25, 0.95])


@pytest.fixture(scope="module")
def town():
    return load_town("Town01")


def test_lane_tensor_poses_match_the_lane_graph(town):
    lt = LaneTensors(town.lanes)
    rng = np.random.default_rng(0)
    lanes = rng.integers(0, len(town.lanes), 50)
    s = rng.uniform(0, 1, 50) * lt.length.numpy()[lanes]
    xy, yaw = lt.pose(torch.as_tensor(lanes), torch.as_tensor(s))
    for k in range(50):
        p, h = town.lanes.pose_at(int(lanes[k]), float(s[k]))
        np.testing.assert_allclose(xy[k].numpy(), p, atol=2e-3)
        assert abs(np.angle(np.exp(1j * (yaw[k].item() - h)))) < 1e-3


def test_route_tensor_projection(town):
    start = town.start(2)
    rt = RouteTensors(2, len(start.route.points) + 1)
    rt.set(0, start.route)
    rt.set(1, town.start(2).route)
    s = torch.tensor([[10.0, 120.0, 250.0]] * 2)
    pts = rt.point_at(s)
    heading = rt.heading_at(s)
    normal = torch.stack([-torch.sin(heading), torch.cos(heading)], -1)
    prog, lat = rt.project(pts + 0.7 * normal)
    np.testing.assert_allclose(prog.numpy(), s.numpy(), atol=0.05)
    np.testing.assert_allclose(lat.numpy(), 0.7, atol=0.05)
    ref_s, ref_lat = start.route.project((pts + 0.7 * normal)[0].numpy())
    np.testing.assert_allclose(prog[0].numpy(), ref_s, atol=1e-3)


def test_route_progress_is_searched_near_the_last_position():
    """An out-and-back route: a point on the way back, next to the start, is near s = 0 only when the
    search is windowed; the global nearest segment is ~200 m further along."""
    class _R:  # the minimal Route surface RouteTensors.set reads
        pass

    out = np.stack([np.linspace(0, 100, 51), np.zeros(51)], 1)
    back = np.stack([np.linspace(100, 0, 51), np.full(51, 3.5)], 1)
    pts = np.concatenate([out, [[100, 1.75]], back])
    r = _R()
    r.points = pts
    r.s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    r.length = float(r.s[-1])
    rt = RouteTensors(1, len(pts) + 1)
    rt.set(0, r)
    probe = torch.tensor([[[5.0, 2.5]]])  # drifted left, closer to the return leg
    s_global, _ = rt.project(probe)
    s_local, lat = rt.project(probe, torch.tensor([0.0]), torch.tensor([25.0]))
    assert s_global.item() > 150.0
    assert abs(s_local.item() - 5.0) < 1e-4 and abs(lat.item() - 2.5) < 1e-4


def test_box_overlap():
    c = torch.tensor([[0.0, 0.0]])
    assert obb_overlap(c, torch.zeros(1), HALF, torch.tensor([[4.4, 0.0]]), torch.zeros(1), HALF).item()
    assert not obb_overlap(c, torch.zeros(1), HALF, torch.tensor([[4.6, 0.0]]), torch.zeros(1), HALF).item()
    # rotated 90 degrees: the long side now points along y
    assert not obb_overlap(c, torch.zeros(1), HALF, torch.tensor([[3.3, 0.0]]), torch.tensor([np.pi / 2]), HALF).item()
    assert obb_overlap(c, torch.zeros(1), HALF, torch.tensor([[3.1, 0.0]]), torch.tensor([np.pi / 2]), HALF).item()
    # diagonal: corner-to-corner gap
    yaw = torch.tensor([np.pi / 4])
    assert not obb_overlap(c, yaw, HALF, torch.tensor([[0.0, 3.0]]), yaw, HALF).item()


def _run(town, steps, density=8.0, seed=0, lane_changes=False):
    from drivesim.world.lane_change import LaneChangeConfig

    lt = LaneTensors(town.lanes)
    tr = Traffic(lt, 1, TrafficConfig(density=density, max_vehicles=24,
                                      lane_changes=LaneChangeConfig(enabled=lane_changes)))
    tr.reset(torch.arange(1), np.random.default_rng(seed), np.array([town.start(1).position]), seed=seed)
    collisions, max_stop = 0, 0
    stopped = torch.zeros(1, 24)
    prev_lane = tr.lane.clone()
    for _ in range(steps):
        tr.step(0.05, None, None, None)
        # every move to another lane follows a legal link (a successor, or a neighbour when changing lanes)
        moved = tr.lane != prev_lane
        for k in torch.nonzero(moved[0]).flatten().tolist():
            old = town.lanes.lanes[prev_lane[0, k].item()]
            assert tr.lane[0, k].item() in old.successors + ([old.left, old.right] if lane_changes else [])
        prev_lane = tr.lane.clone()
        xy, yaw = tr.poses()
        ov = obb_overlap(xy[:, :, None], yaw[:, :, None], HALF, xy[:, None], yaw[:, None], HALF)
        ov &= ~torch.eye(24, dtype=torch.bool)[None] & tr.active[:, :, None] & tr.active[:, None]
        collisions += int(ov.any())
        stopped = torch.where(tr.v < 0.1, stopped + 1, torch.zeros_like(stopped))
        max_stop = max(max_stop, int(stopped.max()))
    return tr, collisions, max_stop


@pytest.mark.slow
def test_traffic_flows_without_collisions_or_gridlock(town):
    tr, collisions, max_stop = _run(town, 1200)
    assert int(tr.active.sum()) == min(24, round(8.0 * tr._road_len.sum() / 1000))
    assert collisions == 0
    assert max_stop < 400  # nobody waits more than 20 s at a junction
    assert 2.0 < tr.v[tr.active].mean().item() < 1.2 * town.spec.speed_limit


@pytest.mark.slow
def test_lane_changing_traffic_on_town03_flows_without_collisions():
    tr, collisions, max_stop = _run(load_town("Town03"), 1200, lane_changes=True)
    assert tr.lane_changes > 5 and collisions == 0 and max_stop < 400


def test_traffic_is_deterministic_per_seed(town):
    a = _run(town, 200, seed=3)[0]
    b = _run(town, 200, seed=3)[0]
    c = _run(town, 200, seed=4)[0]
    assert torch.equal(a.lane, b.lane) and torch.equal(a.s, b.s)
    assert not torch.equal(a.lane, c.lane)


def test_npcs_yield_to_an_ego_committed_to_a_junction(town):
    """An NPC heading for the junction the ego is about to enter waits at the line."""
    lt = LaneTensors(town.lanes)
    tr = Traffic(lt, 1, TrafficConfig(density=0.0, max_vehicles=1))
    node = next(n for n in range(len(town.network.nodes)) if town.network.degree(n) == 4)
    incoming = [l for l in town.lanes.lanes if not l.is_junction and l.successors
                and town.lanes.lanes[l.successors[0]].node == node]
    ego, npc = incoming[0], incoming[1]
    tr.place_routed(torch.arange(1), 0, [[npc.index, npc.successors[0]]], torch.tensor([npc.index]),
                    torch.tensor([npc.length - 30.0]), torch.tensor([8.0]))
    ego_s = torch.tensor([ego.length - 5.0])
    for _ in range(200):
        tr.step(0.05, torch.tensor([ego.index]), ego_s, torch.zeros(1))
    assert tr.lane[0, 0].item() == npc.index and tr.v[0, 0].item() < 0.05
    assert npc.length - tr.s[0, 0].item() < 5.0  # waiting at the stop line (IDM standstill gap to it)
    for _ in range(200):  # the ego has gone: the NPC proceeds into the junction
        beyond = town.lanes.lanes[ego.successors[0]].successors[0]
        tr.step(0.05, torch.tensor([beyond]), torch.tensor([5.0]), torch.zeros(1))
    assert tr.lane[0, 0].item() != npc.index


def test_npcs_stop_behind_a_standing_ego(town):
    """An NPC placed behind the stopped ego on its lane stops at IDM's standstill gap."""
    lt = LaneTensors(town.lanes)
    cfg = TrafficConfig(density=0.0, max_vehicles=1)
    tr = Traffic(lt, 1, cfg)
    lane = max((l for l in town.lanes.lanes if not l.is_junction), key=lambda l: l.length)
    tr.place_routed(torch.arange(1), 0, [[lane.index] + lane.successors], torch.tensor([lane.index]),
                    torch.tensor([2.0]), torch.tensor([8.0]))
    for _ in range(600):
        tr.step(0.05, torch.tensor([lane.index]), torch.tensor([50.0]), torch.zeros(1))
    gap = 50.0 - tr.s[0, 0].item() - cfg.car_length
    assert tr.v[0, 0].item() < 0.05
    assert cfg.min_gap - 0.3 < gap < cfg.min_gap + 1.0


def _two_lane_road():
    town = load_town("Town03")
    lane = max((l for l in town.lanes.lanes if not l.is_junction and l.left >= 0), key=lambda l: l.length)
    return town, lane


def _overtaker(lane, other: tuple[int, float, float] | None = None):
    """An NPC at 8 m/s behind a car standing 60 % along ``lane``; ``other``: a third car
    (lane, s, speed) that keeps its lane."""
    from drivesim.world.lane_change import LaneChangeConfig

    town = load_town("Town03")
    tr = Traffic(LaneTensors(town.lanes), 1, TrafficConfig(density=0.0, max_vehicles=3,
                                                          lane_changes=LaneChangeConfig(enabled=True)))
    tr.place_routed(torch.arange(1), 1, [[lane.index] + lane.successors], torch.tensor([lane.index]),
                    torch.tensor([lane.length * 0.6]), torch.tensor([0.0]))
    tr.speed_cmd[0, 1] = 0.0
    if other is not None:
        tr.place_routed(torch.arange(1), 2, [[other[0]] + town.lanes.lanes[other[0]].successors],
                        torch.tensor([other[0]]), torch.tensor([other[1]]), torch.tensor([other[2]]))
        tr.speed_cmd[0, 2] = other[2]
    tr.lane[0, 0], tr.s[0, 0], tr.v[0, 0], tr.v0[0, 0], tr.active[0, 0] = lane.index, 5.0, 8.0, 10.0, True
    return tr


def test_an_npc_changes_lanes_round_a_stopped_car_on_town03():
    town, lane = _two_lane_road()
    tr = _overtaker(lane)
    stopped_s = float(tr.s[0, 1])
    changed_at = None
    for k in range(400):
        tr.step(0.05, None, None, None)
        xy, _ = tr.poses()
        assert float((xy[0, 0] - xy[0, 1]).norm()) > 2.5  # never into the standing car
        if changed_at is None and int(tr.lane[0, 0]) == lane.left:
            changed_at = k
        if int(tr.lane[0, 0]) == lane.left and float(tr.s[0, 0]) > stopped_s + 10.0:
            break
    assert changed_at is not None and tr.lane_changes >= 1 and float(tr.v[0, 0]) > 5.0  # passed without stopping
    assert int(tr.lane[0, 1]) == lane.index and float(tr.v[0, 1]) == 0.0
    assert 0 < float(tr.lat[0, 0].abs()) or k > changed_at + 40  # the pose slid across, then settled


def test_no_lane_change_into_a_car_alongside():
    town, lane = _two_lane_road()
    tr = _overtaker(lane, other=(lane.left, 5.0, 8.0))  # a car beside it on the left lane, as fast
    for _ in range(300):
        before = tr.lane_changes
        tr.step(0.05, None, None, None)
        xy, _ = tr.poses()
        assert float((xy[0, 0] - xy[0, 2]).norm()) > 2.5
        if tr.lane_changes > before:  # it went only once the other car was no longer alongside
            assert int(tr.lane[0, 2]) != int(tr.lane[0, 0]) or \
                float((xy[0, 0] - xy[0, 2]).norm()) > tr.cfg.car_length + tr.cfg.min_gap
            changed_beside = float((xy[0, 0] - xy[0, 2]).norm())
    assert tr.lane_changes >= 1 and changed_beside > 0
    assert not TrafficConfig().lane_changes.enabled  # off unless asked (the -v0 tasks)
