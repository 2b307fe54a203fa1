"""The scripted expert drives every preset route without infractions and follows the lead safely;
a random policy scores far lower (both printed as one table, `pytest -s`)."""
import numpy as np
import pytest

from drivesim.evaluation import NO_SENSORS, evaluate_grid, expert_policy, make_random_policy, summary_table
from scenes import PRESETS

STARTS = [1, 2, 3, 4]
WORKERS = 2  # cells in two processes: CI has two cores, and each env steps on one
# 30 s Follow episodes hold at least one whole cycle of the lead's profile (cruise 6-10 s, brake
# 3-6 s, stop 2-4 s, go): braking, standing and starting again are in every one
FOLLOW_STEPS = 600


@pytest.fixture(scope="module")
def lanekeep():
    expert = evaluate_grid("DriveSim-LaneKeep-v0", list(PRESETS), STARTS, expert_policy,
                           env_kwargs={"sensors": NO_SENSORS}, workers=WORKERS)
    rand = evaluate_grid("DriveSim-LaneKeep-v0", list(PRESETS), [1], make_random_policy(0),
                         env_kwargs={"sensors": NO_SENSORS}, workers=WORKERS)
    print("\nLaneKeep\n" + summary_table({"expert": expert, "random": rand}))
    return expert, rand


@pytest.mark.slow
def test_expert_completes_every_lanekeep_route_without_infraction(lanekeep):
    expert, _ = lanekeep
    assert len(expert) == 16
    for r in expert:
        assert r.success and r.infraction_free and r.ended_by == "success", r
        assert r.route_completion > 0.99 and r.driving_score > 0.99


@pytest.mark.slow
def test_random_policy_scores_far_lower(lanekeep):
    expert, rand = lanekeep
    assert np.mean([r.driving_score for r in rand]) < 0.2 * np.mean([r.driving_score for r in expert])
    assert np.mean([r.episode_return for r in rand]) < 0.2 * np.mean([r.episode_return for r in expert])
    assert all(r.ended_by in ("collision", "off_road", "off_route", "timeout") for r in rand), rand


@pytest.mark.slow
def test_expert_follows_the_lead_without_collision_inside_the_safe_band():
    expert = evaluate_grid("DriveSim-Follow-v0", list(PRESETS), STARTS, expert_policy,
                           env_kwargs={"sensors": NO_SENSORS, "max_episode_steps": FOLLOW_STEPS}, workers=WORKERS)
    rand = evaluate_grid("DriveSim-Follow-v0", ["Town01"], [1], make_random_policy(1),
                         env_kwargs={"sensors": NO_SENSORS, "max_episode_steps": FOLLOW_STEPS})
    print("\nFollow\n" + summary_table({"expert": expert, "random": rand}))
    for r in expert:
        assert r.collision_free and not r.off_road and r.ended_by in ("success", "timeout"), r
        assert r.extra["safe_band_fraction"] >= 0.9, r
    assert np.mean([r.extra["safe_band_fraction"] for r in rand]) < 0.5


def test_a_car_past_the_route_end_is_no_leader():
    """A car beyond the route's end projects onto the end point; it must not count as a
    standing leader there (the expert once waited for one forever at a route ending before a
    junction)."""
    import gymnasium as gym
    import torch

    env = gym.make("DriveSim-LaneKeep-v0", town="Town02", start=1, traffic_density=0.0, sensors=NO_SENSORS)
    env.reset(seed=0)
    base = env.unwrapped
    routes = base.route
    n = int(routes.count[0])
    end = routes.points[0, n - 1]
    direction = (end - routes.points[0, n - 2]) / (end - routes.points[0, n - 2]).norm()
    base.route.s = routes.length - 20.0  # the ego 20 m before the end
    view = base.npc_view
    active = torch.zeros_like(view["active"])
    active[0, 0] = True
    for offset, is_leader in ((6.0, False), (-6.0, True)):  # 6 m past the end, 6 m before it
        xy = view["xy"].clone()
        xy[0, 0] = end + offset * direction
        base.npc_view = {**view, "xy": xy, "active": active}
        gap, _ = base.vehicle_ahead_on_route()
        assert (gap.item() < 20.0) == is_leader, (offset, gap.item())
    env.close()


@pytest.mark.slow
def test_the_expert_brakes_for_a_car_cutting_in():
    """Town03 Start 1 with lane-changing traffic: the expert drives at speed when a slower car on
    the lane to its left changes into its lane 6 m ahead of its bumper. The expert brakes below
    the intruder's speed, keeps a gap, and no collision is counted."""
    import gymnasium as gym
    import torch

    from drivesim.expert import ScriptedExpert
    from drivesim.world.vehicle import SPEED

    env = gym.make("DriveSim-LaneKeep-v0", town="Town03", start=1, traffic_density=0.0, sensors=NO_SENSORS,
                   traffic={"max_vehicles": 1, "lane_changes": {"enabled": True}})
    env.reset(seed=0)
    u = env.unwrapped
    expert = ScriptedExpert(u)
    for _ in range(60):  # up to speed on the first lane
        env.step(expert.act())
    ego_lane, ego_s = int(u._ego_lane[0]), float(u._ego_s[0])
    left = u.town.lanes.lanes[ego_lane].left
    assert left >= 0 and float(u.vehicle.state[0, SPEED]) > 6.0
    tr = u.traffic
    front = ego_s + u.vehicle_cfg.length / 2 + 6.0 + tr.cfg.car_length / 2  # its rear 6 m past the ego's bumper
    tr.place_routed(torch.arange(1), 0, [[left] + u.town.lanes.lanes[left].successors], torch.tensor([left]),
                    torch.tensor([front]), torch.tensor([3.0]))
    tr.speed_cmd[0, 0] = 3.0
    tr._change_lanes(torch.tensor([[True]]), torch.tensor([[ego_lane]]), torch.tensor([[front]]))
    gaps, speeds = [], []
    for _ in range(80):
        _, _, terminated, _, info = env.step(expert.act())
        gap, _ = u.vehicle_ahead_on_route()
        gaps.append(float(gap[0]))
        speeds.append(float(u.vehicle.state[0, SPEED]))
        assert not bool(info["collision_vehicle"][0]) and not bool(terminated[0])
    assert min(gaps) > 1.0 and min(speeds) < 3.5
    env.close()


def test_a_stopped_expert_behind_a_close_car_holds_with_pedal_zero():
    """Closer than its standstill gap the expert brakes fully while moving; once stopped its label
    is the least brake that holds the car (0), the same action as a full brake at 0 m/s."""
    import gymnasium as gym
    import torch

    from drivesim.expert import ScriptedExpert
    from drivesim.world.vehicle import SPEED

    env = gym.make("DriveSim-LaneKeep-v0", town="Town03", start=1, traffic_density=0.0, sensors=NO_SENSORS,
                   traffic={"max_vehicles": 1})
    env.reset(seed=0)
    u = env.unwrapped
    lane, ego_s = int(u._ego_lane[0]), float(u._ego_s[0])
    tr = u.traffic
    rear_gap = 1.0  # m from the ego's bumper to the car's rear, under 0.75 of the 3 m standstill gap
    front = ego_s + u.vehicle_cfg.length / 2 + rear_gap + tr.cfg.car_length / 2
    tr.place_routed(torch.arange(1), 0, [[lane] + u.town.lanes.lanes[lane].successors], torch.tensor([lane]),
                    torch.tensor([front]), torch.tensor([0.0]))
    env.step(torch.zeros(1, 2))  # the NPC view the expert reads is refreshed by a step
    gap, _ = u.vehicle_ahead_on_route()
    assert float(gap[0]) < 2.25
    expert = ScriptedExpert(u)
    u.vehicle.state[0, SPEED] = 0.0
    assert float(expert.act()[0, 1]) == 0.0
    u.vehicle.state[0, SPEED] = 5.0
    assert float(expert.act()[0, 1]) == -1.0
    env.close()
