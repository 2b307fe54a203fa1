"""Pedestrians: walkers cross at the zebra only when no car is coming, an NPC waits for one on
the road and goes when the road is clear, the expert drives among them without a hit, a hit
ends the episode with the infraction counted (0.50 on the driving score), and the semantic
camera sees a walker as a pedestrian."""
import gymnasium as gym
import numpy as np
import pytest
import torch

import drivesim  # noqa: F401  (registers the envs)
from drivesim.roads.lane_tensors import LaneTensors
from drivesim.world.pedestrians import CROSS, LEAVE, WAIT, PedestrianConfig, Pedestrians
from drivesim.sensors.semantic import CLASS_ID
from drivesim.world.traffic import Traffic, TrafficConfig
from scenes import load_town

NO_SENSORS = {"rgb": {"enabled": False}, "depth": {"enabled": False}, "lidar": {"enabled": False}}
FAR = np.full((1, 1, 2), 1e4)


@pytest.fixture(scope="module")
def town():
    return load_town("Town01")


def _walker_at_the_crossing(town, **cfg) -> Pedestrians:
    peds = Pedestrians(town, PedestrianConfig(enabled=True, count=1, jaywalk_probability=0.0, **cfg))
    peds.bind(1, "cpu")
    peds.reset(torch.arange(1), np.random.default_rng(0))
    road = peds.roads[peds.road[0, 0]]
    peds.u[0, 0] = road.crossing - 0.5
    return peds


def test_a_walker_waits_for_a_coming_car_and_crosses_when_the_road_is_clear(town):
    peds = _walker_at_the_crossing(town)
    road = peds.roads[peds.road[0, 0]]
    spot, heading = road.frame(road.crossing)
    car = (spot - 30.0 * heading)[None, None]  # 30 m away, coming at 10 m/s
    yaw = np.full((1, 1), np.arctan2(heading[1], heading[0]))
    for _ in range(100):
        peds.step(0.05, car, np.full((1, 1), 10.0), yaw)
    assert peds.phase[0, 0] == WAIT and not peds.blocks[0][0]
    start_side = np.sign(peds.d[0, 0])
    seen = set()
    for _ in range(600):
        peds.step(0.05, FAR, np.zeros((1, 1)), np.zeros((1, 1)))
        seen.add(int(peds.phase[0, 0]))
        if peds.phase[0, 0] == CROSS:
            lanes = {lane for lane, _ in peds.obstacles()[0].tolist()}
            assert {int(lane) for lane in lanes} == {lane for lane, _, _ in road.lanes}  # every lane of its road
    assert CROSS in seen and LEAVE in seen and np.sign(peds.d[0, 0]) == -start_side
    with pytest.raises(ValueError, match="world.pedestrians.speed"):
        gym.make("DriveSim-LaneKeep-v0", world={"pedestrians": {"enabled": True, "speed": [2.0, 1.0]}})


def test_an_npc_waits_for_a_walker_on_its_lane_and_goes_when_it_has_crossed(town):
    lt = LaneTensors(town.lanes)
    lane = max((l for l in town.lanes.lanes if not l.is_junction), key=lambda l: l.length)
    tr = Traffic(lt, 1, TrafficConfig(density=0.0, max_vehicles=1))
    tr.place_routed(torch.arange(1), 0, [[lane.index] + lane.successors], torch.tensor([lane.index]),
                    torch.tensor([2.0]), torch.tensor([8.0]))
    walker = torch.tensor([[[float(lane.index), 40.0]]])
    for _ in range(400):
        tr.step(0.05, None, None, None, obstacles=walker)
    assert tr.v[0, 0].item() < 0.05 and 40.0 - tr.s[0, 0].item() > 2.0
    for _ in range(100):
        tr.step(0.05, None, None, None, obstacles=torch.full((1, 1, 2), -1.0))
    assert tr.s[0, 0].item() > 40.0


@pytest.mark.slow
def test_the_expert_drives_among_walkers_and_a_hit_ends_the_episode():
    from drivesim.expert import ScriptedExpert

    env = gym.make("DriveSim-LaneKeep-v0", town="Town01", start=1, traffic_density=0.0, sensors=NO_SENSORS,
                   world={"pedestrians": {"enabled": True, "count": 16}}, max_episode_steps=2500)
    u = env.unwrapped
    expert = ScriptedExpert(env)
    env.reset(seed=0)
    peds = u.features[0].peds
    crossings = 0
    while True:
        before = peds.phase.copy()
        _, _, term, trunc, info = env.step(expert.act())
        crossings += int(((peds.phase == CROSS) & (before != CROSS)).sum())
        if term.any() or trunc.any():
            break
    assert bool(info["success"][0]) and int(info["num_collisions_pedestrian"][0]) == 0 and crossings > 5
    # a walker stepping out 12 m ahead of a car at full pedal
    env.reset(seed=0)
    for _ in range(40):
        env.step(torch.tensor([[0.0, 1.0]]))
    ego = u.vehicle.state[0]
    ahead = ego[:2].numpy() + 12.0 * np.array([np.cos(ego[2].item()), np.sin(ego[2].item())])
    peds.place_standing(0, 0, ahead)
    for _ in range(60):
        _, _, term, _, info = env.step(torch.tensor([[0.0, 1.0]]))
        if term.any():
            break
    assert bool(info["collision_pedestrian"][0]) and bool(term[0]) and int(info["num_collisions_pedestrian"][0]) == 1
    assert float(info["driving_score"][0]) == pytest.approx(0.5 * float(info["route_completion"][0]), rel=1e-5)
    env.close()


@pytest.mark.slow
def test_the_semantic_camera_sees_a_walker_as_a_pedestrian():
    env = gym.make("DriveSim-LaneKeep-v0", town="Town01", start=1, traffic_density=0.0,
                   world={"pedestrians": {"enabled": True, "count": 1}},
                   sensors={**NO_SENSORS, "semantic": {"enabled": True, "width": 64, "height": 64}})
    env.reset(seed=0)
    u = env.unwrapped
    peds = u.features[0].peds
    ego = u.vehicle.state[0]
    ahead = ego[:2].numpy() + 6.0 * np.array([np.cos(ego[2].item()), np.sin(ego[2].item())])
    peds.place_standing(0, 0, ahead)
    obs, *_ = env.step(torch.zeros(1, 2))
    semantic = obs["semantic"][0].numpy()
    assert (semantic == CLASS_ID["pedestrian"]).sum() > 20, (semantic == CLASS_ID["pedestrian"]).sum()
    env.close()
