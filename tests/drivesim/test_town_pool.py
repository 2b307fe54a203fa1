"""``town=[...]``: a pool of towns, one drawn per full reset (the same seed, the same town), the
scene rebuilt there, and the expert drives the new town's route; a bad name in the pool is
refused naming its index."""
import gymnasium as gym
import pytest
import torch

import drivesim  # noqa: F401  (registers the envs)
from drivesim.expert import ScriptedExpert

NO_SENSORS = {"rgb": {"enabled": False}, "depth": {"enabled": False}, "lidar": {"enabled": False}}
POOL = ["random:5", "random:6", "Town02"]


def test_each_full_reset_draws_a_town_of_the_pool_and_rebuilds_the_scene_there():
    env = gym.make("DriveSim-Navigate-v0", town=POOL, sensors=NO_SENSORS, route_length=(100.0, 200.0),
                   max_episode_steps=60)
    u = env.unwrapped
    towns = {}
    for seed in range(8):
        env.reset(seed=seed)
        name = u.town.name
        towns.setdefault(seed, name)
        assert towns[seed] == name
        lanes = u.town.lanes
        start = u.route.points[0, 0, :2].numpy()
        nearest = min(float(((lane.points[:, :2] - start) ** 2).sum(1).min()) for lane in lanes.lanes)
        assert nearest < 1.0  # the route starts on a lane of this town
        expert = ScriptedExpert(u)
        for _ in range(60):
            *_, term, trunc, info = env.step(expert.act())
            if term.any() or trunc.any():
                break
        assert float(info["progress_m"][0]) > 5.0 and not bool(info["fail"][0])
    assert len(set(towns.values())) >= 2
    env.reset(seed=3)
    assert u.town.name == towns[3]  # the same seed, the same town
    env.close()


def test_a_bad_town_in_the_pool_is_refused_naming_its_index():
    with pytest.raises(ValueError, match=r"town\[1\]"):
        gym.make("DriveSim-Navigate-v0", town=["Town01", "Town99"], sensors=NO_SENSORS)
    with pytest.raises(ValueError, match="town: an empty list"):
        gym.make("DriveSim-Navigate-v0", town=[], sensors=NO_SENSORS)
