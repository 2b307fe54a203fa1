"""Time of day and weather: the sun follows the hour, fog follows Koschmieder's law from the
camera's own depth, rain darkens the surfaces and drops LiDAR beams, fog cuts the LiDAR's
range, randomisation follows the episode seed, and it is all off by default."""
import math

import gymnasium as gym
import numpy as np
import pytest
import torch

import drivesim  # noqa: F401
from drivesim.envs.world import WorldConfig
from drivesim.evaluation import NO_SENSORS
from drivesim.sensors.config import LidarConfig
from drivesim.sensors.lidar import LidarSampler
from drivesim.world.weather import (HORIZON, NIGHT_AMBIENT, WeatherConfig, WeatherState, apply_to_colour, draw_state,
                             follow_sun, sun_entities)
from scenes.configtools import from_dict


@pytest.mark.parametrize("weather, key", [({"time_of_day_h": 25}, "world.weather.time_of_day_h"),
                                          ({"fog_visibility_m": 2.0}, "world.weather.fog_visibility_m"),
                                          ({"rain": 1.5}, "world.weather.rain"), ({"snow": 1}, "world.weather.snow"),
                                          ({"shadows": "yes"}, "world.weather.shadows"),
                                          ({"shadow_extent_m": 1.0}, "world.weather.shadow_extent_m"),
                                          ({"npc_beams": 10}, "world.weather.npc_beams")])
def test_bad_weather_is_refused_naming_the_key(weather, key):
    with pytest.raises(ValueError, match=f"^{key}"):
        from_dict(WorldConfig, {"weather": weather}, "world")


def test_the_sun_follows_the_hour():
    noon, dawn, night = (WeatherState(h, math.inf, 0.0) for h in (12.0, 7.0, 23.0))
    assert math.degrees(noon.sun_elevation) == pytest.approx(70.0) and noon.daylight == 1.0
    assert 0.0 < dawn.daylight < 0.5 and night.daylight == 0.0
    assert night.ambient() == pytest.approx(NIGHT_AMBIENT.tolist())
    direction, colour = noon.sun()
    assert direction[2] < -0.9 and min(colour) > 1.0  # high and bright
    assert max(night.sun()[1]) == 0.0
    assert not WorldConfig().weather.enabled


def test_fog_follows_koschmieder_and_rain_darkens_surfaces():
    rgb = torch.full((1, 1, 4, 3), 100, dtype=torch.uint8)
    depth = torch.tensor([[[0.0, 50.0, 100.0, 1e38]]])
    foggy = WeatherState(12.0, 100.0, 0.0)
    out = apply_to_colour(rgb, depth, foggy, 1e30).float()[0, 0]
    fog = torch.as_tensor(HORIZON * foggy.sky_tint() * 255.0)
    for i, d in enumerate([0.0, 50.0, 100.0]):
        t = math.exp(-3.0 * d / 100.0)  # contrast 5 % at the visibility distance
        torch.testing.assert_close(out[i], 100 * t + fog.float() * (1 - t), atol=0.6, rtol=0)
    torch.testing.assert_close(out[3], fog.float(), atol=0.6, rtol=0)  # the sky is all fog
    wet = apply_to_colour(rgb, depth, WeatherState(12.0, math.inf, 1.0), 1e30)
    assert wet[0, 0, :3].tolist() == [[75, 75, 75]] * 3  # surfaces 25 % darker at rain 1


def test_rain_drops_lidar_beams_and_fog_cuts_its_range():
    sampler = LidarSampler(LidarConfig(num_points=256, dropoff_prob=0.1))
    gen = torch.Generator().manual_seed(0)
    kept = float(sampler.draw(4, gen, extra_dropoff=0.3).keep.float().mean())
    assert kept == pytest.approx(0.6, abs=0.02)
    g = sampler.geometry
    wall = torch.full((1, sampler.cfg.ring_cameras, g.height, g.width), 1 / 30.0)  # 30 m away all round
    assert float(sampler(wall, gen).points.norm(dim=-1).max()) > 25.0
    assert int(sampler(wall, gen, max_range=20.0).num_returns[0]) == 0  # all beyond the fog


def test_randomised_weather_follows_the_episode_seed():
    cfg = WeatherConfig(enabled=True, randomize=True)
    states = [draw_state(cfg, np.random.default_rng([s, 0x57])) for s in range(40)]
    assert draw_state(cfg, np.random.default_rng([3, 0x57])) == states[3]
    hours = [s.time_of_day_h for s in states]
    assert 7.0 <= min(hours) and max(hours) <= 17.0 and len(set(hours)) == 40
    assert 0 < sum(math.isfinite(s.fog_visibility_m) for s in states) < 40
    assert 0 < sum(s.rain > 0 for s in states) < 40


@pytest.mark.slow
def test_night_is_darker_than_noon_in_the_camera_and_fog_hides_the_distance():
    means = {}
    for name, weather in {"noon": {"enabled": True}, "night": {"enabled": True, "time_of_day_h": 23.0},
                          "fog": {"enabled": True, "fog_visibility_m": 20.0}}.items():
        env = gym.make("DriveSim-LaneKeep-v0", town="Town01", start=1, traffic_density=0.0, world={"weather": weather},
                       sensors={**NO_SENSORS, "rgb": {"enabled": True, "width": 48, "height": 48},
                                "depth": {"enabled": True, "width": 48, "height": 48}})
        obs, _ = env.reset(seed=0)
        assert env.unwrapped.weather_state is not None
        rgb, depth = obs["rgb"][0].float(), obs["depth"][0]
        means[name] = float(rgb.mean())
        if name == "fog":
            far = depth > 60.0  # three visibilities: 0.01 % of the scene's contrast left
            assert far.any() and float(rgb[far].std(0).max()) < 3.0  # one colour: the fog's
        env.close()
    assert means["night"] < means["noon"] / 3


def _late_afternoon_frames(shadows: bool, follow: bool = True) -> list[tuple[np.ndarray, np.ndarray]]:
    """(RGB, depth) at two spots of Town01's first road, 186 m and more from the origin, at 16.5 h."""
    from drivesim.envs import features

    env = gym.make("DriveSim-LaneKeep-v0", town="Town01", start=1, traffic_density=0.0,
                   world={"weather": {"enabled": True, "time_of_day_h": 16.5, "shadows": shadows}},
                   sensors={"rgb": {"width": 160, "height": 120}, "depth": {"width": 160, "height": 120},
                            "lidar": {"enabled": False}})
    env.reset(seed=1)
    u = env.unwrapped
    if not follow:  # the shadow box back at the world origin, and kept there
        u.features = [f for f in u.features if not isinstance(f, features.ShadowsFeature)]
        follow_sun(sun_entities(u.scene), torch.zeros(1, 2))
    lane = u.town.lanes.lanes[u.town.starts[0].route.lanes[0]]
    out = []
    for s_along in (30.0, 65.0):
        xy, yaw = u.town.lanes.pose_at(lane.index, s_along)
        u.vehicle.reset(torch.arange(1), torch.tensor(np.array([xy])), torch.tensor([yaw]))
        for _ in range(2):
            obs, *_ = env.step(torch.tensor([[0.0, -1.0]]))
        out.append((obs["rgb"][0].cpu().numpy()[..., :3].astype(int).sum(-1), obs["depth"][0].cpu().numpy()))
    env.close()
    return out


@pytest.mark.slow
def test_the_sun_casts_shadows_around_the_ego_in_colour_only():
    """In the late afternoon the buildings shade the road: with shadows on, part of the frame is
    clearly darker and none brighter, the depth is the same, and the shadows move with the ego
    (held at the world origin, 186 m away, they are not in its frames)."""
    lit = _late_afternoon_frames(False)
    for (rgb, depth), (rgb_lit, depth_lit) in zip(_late_afternoon_frames(True), lit):
        darker = rgb_lit - rgb
        assert (darker > 30).mean() > 0.03 and (darker < -6).mean() == 0.0
        np.testing.assert_array_equal(depth, depth_lit)
    for (rgb, _), (rgb_lit, _) in zip(_late_afternoon_frames(True, follow=False), lit):
        assert ((rgb_lit - rgb) > 30).mean() < 0.001
