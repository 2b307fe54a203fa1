"""DriveSim-Navigate-v0: a random route per episode seed (the same for the same seed), the
expert completes it through the signalised junctions without a red light, the weather is drawn
per episode, a car that stands still is ended as blocked, and bad kwargs are refused naming the
key."""
import gymnasium as gym
import pytest
import torch

import drivesim  # noqa: F401  (registers the envs)
from drivesim.expert import ScriptedExpert

NO_SENSORS = {"rgb": {"enabled": False}, "depth": {"enabled": False}, "lidar": {"enabled": False}}


def _env(**kwargs):
    return gym.make("DriveSim-Navigate-v0", town="Town01", sensors=NO_SENSORS, **kwargs)


def test_routes_are_random_per_seed_and_repeat_for_a_seed():
    env = _env(route_length=(150.0, 400.0))
    u = env.unwrapped
    firsts = {}
    for seed in (0, 1, 0):
        env.reset(seed=seed)
        key = (round(float(u.route.points[0, 0, 0]), 3), round(float(u.route.length[0]), 3))
        assert 150.0 <= key[1] <= 400.0 + 1.0
        assert firsts.setdefault(seed, key) == key
    assert firsts[0] != firsts[1]
    assert u.lights is not None and u.world_cfg.pedestrians.enabled  # lights and walkers on by default in Navigate
    env.close()


def test_the_weather_is_drawn_per_episode_unless_given():
    env = _env()
    hours = set()
    for seed in range(4):
        env.reset(seed=seed)
        hours.add(round(env.unwrapped.weather_state.time_of_day_h, 3))
    assert len(hours) == 4 and all(7.0 <= h <= 17.0 for h in hours)
    env.close()
    fixed = _env(world={"weather": {"time_of_day_h": 23.0}})
    fixed.reset(seed=0)
    assert fixed.unwrapped.weather_state.time_of_day_h == 23.0
    fixed.close()
    off = _env(world={"weather": {"enabled": False}})
    off.reset(seed=0)
    assert off.unwrapped.weather_state is None
    off.close()


def test_a_car_that_stands_still_is_ended_as_blocked():
    env = _env(blocked_s=2.0, max_episode_steps=200, world={"traffic_lights": {"enabled": False}})
    env.reset(seed=0)
    assert env.unwrapped.lights is None
    for k in range(200):
        _, _, term, trunc, info = env.step(torch.tensor([[0.0, -1.0]]))
        if term.any() or trunc.any():
            break
    assert bool(info["blocked"][0]) and bool(info["fail"][0]) and bool(term[0])
    assert k + 1 == pytest.approx(2.0 / env.unwrapped.vehicle_cfg.dt, abs=2)
    env.close()


@pytest.mark.parametrize("kwargs, key", [({"route_length": (500.0, 100.0)}, "route_length"),
                                         ({"blocked_s": -1}, "blocked_s"),
                                         ({"world": {"traffic_lights": {"green_s": 0.0}}},
                                          "world.traffic_lights.green_s")])
def test_bad_navigate_kwargs_name_the_key(kwargs, key):
    with pytest.raises(ValueError, match="^" + key.replace(".", r"\.")):
        _env(**kwargs)


@pytest.mark.slow
def test_the_expert_completes_random_routes_without_running_a_red_light():
    env = _env(route_length=(300.0, 600.0))
    expert = ScriptedExpert(env)
    met_red = False
    for seed in (0, 1):
        env.reset(seed=seed)
        while True:
            _, _, term, trunc, info = env.step(expert.act())
            met_red |= int(info["traffic_light"][0]) == 2
            if term.any() or trunc.any():
                break
        assert bool(info["success"][0]), {k: float(v[0]) for k, v in info.items() if v.numel() == 1}
        assert int(info["num_red_lights"][0]) == 0 and float(info["driving_score"][0]) > 0.95
    assert met_red
    env.close()


def test_the_score_term_sums_to_the_episodes_driving_score():
    """``rewards.score``: each step's change in the driving score, so its sum over the episode is
    the weight × the final driving score (the expert's, and full throttle's into whatever it hits)."""
    env = _env(route_length=(60.0, 150.0), max_episode_steps=400, rewards={"score": 100.0})
    for seed, drive in ((0, "expert"), (1, "throttle")):
        env.reset(seed=seed)
        expert = ScriptedExpert(env.unwrapped)
        total = 0.0
        for _ in range(400):
            action = expert.act() if drive == "expert" else torch.tensor([[0.3, 1.0]])
            _, _, term, trunc, info = env.step(action)
            total += float(info["reward_score"][0])
            if term.any() or trunc.any():
                break
        assert total == pytest.approx(100.0 * float(info["driving_score"][0]), abs=1e-3)
        assert total > 0
    env.close()
    plain = _env(max_episode_steps=5)
    plain.reset(seed=0)
    assert "reward_score" not in plain.step(torch.zeros(1, 2))[4]  # off by default: the rewards as before
    plain.close()
