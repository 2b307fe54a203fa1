"""Headlights at night: the ego's beam lights the road ahead, the NPCs' lamps are seen in the
dark, and the NPC cars nearest the ego light the road in front of them; by day all are off."""
import gymnasium as gym
import numpy as np
import pytest
import torch

import drivesim  # noqa: F401
from drivesim.envs import features
from drivesim.evaluation import NO_SENSORS


def _place_oncoming(u, ahead_m: float) -> None:
    """NPC 0 standing ``ahead_m`` ahead of the ego in the oncoming lane of its road, facing it."""
    lanes = u.town.lanes
    ego_lane, s_ego = int(u._ego_lane[0]), float(u._ego_s[0])
    heading = lambda k: np.arctan2(*(lanes.lanes[k].points[-1] - lanes.lanes[k].points[0])[::-1])  # noqa: E731
    road = lanes.lanes[ego_lane].road
    oncoming = next(l.index for l in lanes.lanes if l.road == road and np.cos(heading(l.index) - heading(ego_lane)) < 0)
    u.traffic.place_routed(torch.arange(1), 0, [[oncoming] + lanes.lanes[oncoming].successors],
                           torch.tensor([oncoming]),
                           torch.tensor([lanes.lanes[oncoming].length - s_ego - ahead_m]), torch.tensor([0.0]))
    u.traffic.speed_cmd[0, 0] = 0.0


@pytest.mark.slow
def test_the_headlights_light_the_road_ahead_at_night_only():
    lit = {}
    for hour in (12.0, 23.0):
        env = gym.make("DriveSim-LaneKeep-v0", town="Town01", start=1, traffic_density=0.0,
                       world={"weather": {"enabled": True, "time_of_day_h": hour}},
                       sensors={**NO_SENSORS, "rgb": {"enabled": True, "width": 64, "height": 64}})
        obs, _ = env.reset(seed=0)
        lights = env.unwrapped.appearance.headlights
        lit[hour] = (max(lights[0].color), obs["rgb"][0].float())
        env.close()
    assert lit[12.0][0] == 0.0 and lit[23.0][0] > 0.0
    night = lit[23.0][1]
    road_ahead, sky = night[44:60, 24:40].mean(), night[:8].mean()
    assert road_ahead > 2.0 * night[44:60, :6].mean()  # the beam's pool on the road, darker at the side
    assert sky < 40.0


@pytest.mark.slow
def test_npc_cars_show_their_lamps_at_night():
    """A car standing 15 m ahead in the oncoming lane at 23 h: its two lamps are the only bright
    pixels above the road once the ego's own headlight pool is cut off; without the car none."""
    env = gym.make("DriveSim-LaneKeep-v0", town="Town01", start=1, traffic_density=0.0, traffic={"max_vehicles": 1},
                   world={"weather": {"enabled": True, "time_of_day_h": 23.0}},
                   sensors={**NO_SENSORS, "rgb": {"enabled": True, "width": 640, "height": 480}})
    env.reset(seed=0)
    u = env.unwrapped
    _place_oncoming(u, 15.0)
    bright = []
    for shown in (True, False):
        u.traffic.active[0, 0] = shown
        for _ in range(2):
            obs, *_ = env.step(torch.zeros(1, 2))
        rgb = obs["rgb"][0].numpy()[:280]  # above the ego's headlight pool
        bright.append(int((rgb.min(-1) > 180).sum()))
    env.close()
    assert bright[0] > 8 and bright[1] == 0, bright


def _oncoming_car_frame(hour: float, beams: bool) -> tuple[np.ndarray, list]:
    """The ego's camera at ``hour`` with a car standing 30 m ahead in the oncoming lane, facing it;
    without ``beams`` the NPC beam pool is taken out. Returns the frame's brightness and the pool's colours."""
    env = gym.make("DriveSim-LaneKeep-v0", town="Town01", start=1, traffic_density=0.0, traffic={"max_vehicles": 1},
                   world={"weather": {"enabled": True, "time_of_day_h": hour}},
                   sensors={**NO_SENSORS, "rgb": {"enabled": True, "width": 320, "height": 240}})
    env.reset(seed=0)
    u = env.unwrapped
    pool = next(f for f in u.features if isinstance(f, features.NpcBeamsFeature))
    if not beams:
        u.features.remove(pool)
    _place_oncoming(u, 30.0)
    for _ in range(3):
        obs, *_ = env.step(torch.zeros(1, 2))
    colours = [list(spot.color) for _, spot in pool.model.beams[0]]
    env.close()
    return obs["rgb"][0].numpy()[..., :3].astype(int).sum(-1), colours


@pytest.mark.slow
def test_the_nearest_npc_cars_light_the_road_at_night():
    """At 23 h the oncoming car's beam lights a pool of road in front of it that is dark without
    the beam (nothing gets darker); one beam of the pool is on, on that car; at noon all are off."""
    lit, colours = _oncoming_car_frame(23.0, beams=True)
    dark, _ = _oncoming_car_frame(23.0, beams=False)
    brighter = lit - dark
    assert (brighter > 30).sum() > 50 and (brighter < -6).sum() == 0
    assert sum(max(c) > 0 for c in colours) == 1
    _, day = _oncoming_car_frame(12.0, beams=True)
    assert all(max(c) == 0 for c in day)
