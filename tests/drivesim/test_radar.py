"""The forward radar: beam geometry, radial velocity from the actors' true velocities, the random
pick of detections, and, in a Follow episode, detections of the lead that agree with the labels."""
import math

import gymnasium as gym
import pytest
import torch

import drivesim  # noqa: F401
from drivesim.dataset.labels import step_labels
from drivesim.expert import ScriptedExpert
from drivesim.sensors.config import RadarConfig
from drivesim.sensors.radar import ALTITUDE, AZIMUTH, RANGE, VELOCITY, RadarSensor

RADAR_ONLY = {"rgb": False, "depth": False, "lidar": False, "state": {"route": "command"}}


def _sensor(**kw) -> RadarSensor:
    return RadarSensor(RadarConfig(enabled=True, **kw), None, torch.device("cpu"))


def _ego(speed: float, yaw: float = 0.0, x: float = 0.0, y: float = 0.0) -> torch.Tensor:
    return torch.tensor([[x, y, yaw, speed, 0.0, 0.0]])


def test_a_wall_ahead_gives_its_range_per_beam_and_minus_the_ego_speed_along_each_beam():
    radar = _sensor(rows=4, cols=8, num_detections=32, horizontal_fov_deg=40.0, vertical_fov_deg=8.0)
    depth = 20.0  # a wall 20 m ahead of the sensor, facing it
    det = radar.detect(torch.full((1, 4, 8), 1.0 / depth), _ego(speed=10.0, yaw=0.7, x=5.0, y=-3.0), None)[0]
    assert det.shape == (32, 4) and (det[:, RANGE] > 0).all()
    cos_beam = torch.cos(det[:, AZIMUTH]) * torch.cos(det[:, ALTITUDE])
    assert torch.allclose(det[:, RANGE] * cos_beam, torch.full((32,), depth), atol=1e-3)
    assert torch.allclose(det[:, VELOCITY], -10.0 * cos_beam, atol=1e-3)  # closing at the ego's speed
    assert det[:, AZIMUTH].abs().max() < math.radians(20.0) and det[:, ALTITUDE].abs().max() < math.radians(4.0)
    assert set(det[:, AZIMUTH].gt(0).tolist()) == {True, False}  # beams both left and right


def test_a_car_ahead_moves_with_its_own_velocity_and_missing_beams_are_zero_rows():
    radar = _sensor(rows=2, cols=4, num_detections=8, horizontal_fov_deg=10.0, vertical_fov_deg=2.0,
                    mount_xyz=(0.0, 0.0, 0.6))
    inv = torch.zeros(1, 2, 4)
    inv[0, :, 1:3] = 1.0 / 15.0  # the two middle columns hit something 15 m ahead; the rest nothing
    npc = {"xy": torch.tensor([[[17.0, 0.0], [60.0, 30.0]]]), "yaw": torch.tensor([[0.0, 1.0]]),
           "v": torch.tensor([[6.0, 9.0]]), "active": torch.tensor([[True, True]])}
    det = radar.detect(inv, _ego(speed=8.0), npc, torch.Generator().manual_seed(0))[0]
    hits = det[det[:, RANGE] > 0]
    assert len(hits) == 4 and (det[det[:, RANGE] == 0] == 0).all()
    assert torch.allclose(hits[:, VELOCITY], (6.0 - 8.0) * torch.cos(hits[:, AZIMUTH]) * torch.cos(hits[:, ALTITUDE]),
                          atol=1e-3)  # the car's 6 m/s, not static scenery's 0
    npc["active"][:] = False  # a parked-away NPC slot is no car: the hit is static
    det = radar.detect(inv, _ego(speed=8.0), npc)[0]
    hits = det[det[:, RANGE] > 0]
    assert torch.allclose(hits[:, VELOCITY], -8.0 * torch.cos(hits[:, AZIMUTH]) * torch.cos(hits[:, ALTITUDE]),
                          atol=1e-3)


def test_detections_are_a_random_subset_of_the_hits_and_noise_follows_the_generator():
    radar = _sensor(rows=4, cols=8, num_detections=10, range_noise_m=0.5, velocity_noise_mps=0.2)
    inv = torch.full((1, 4, 8), 1 / 30.0)
    a = radar.detect(inv, _ego(5.0), None, torch.Generator().manual_seed(1))
    b = radar.detect(inv, _ego(5.0), None, torch.Generator().manual_seed(1))
    c = radar.detect(inv, _ego(5.0), None, torch.Generator().manual_seed(2))
    assert torch.equal(a, b) and not torch.equal(a, c)
    assert (a[0, :, RANGE] > 0).all() and len(set(a[0, :, AZIMUTH].tolist())) > 1
    # noise never turns a hit into a "no detection" row (range 0)
    loud = _sensor(rows=4, cols=8, num_detections=32, range_noise_m=5.0)
    det = loud.detect(torch.full((1, 4, 8), 1.0), _ego(0.0), None, torch.Generator().manual_seed(0))
    assert (det[0, :, RANGE] > 0).all()


@pytest.mark.parametrize("key, value", [("num_detections", 0), ("num_detections", 300), ("rows", 0),
                                        ("horizontal_fov_deg", 150.0), ("range_noise_m", -1.0)])
def test_bad_radar_settings_are_refused_with_the_key(key, value):
    with pytest.raises(ValueError, match=f"radar.{key}"):
        gym.make("DriveSim-LaneKeep-v0", town="Town02", sensors={**RADAR_ONLY, "radar": {"enabled": True, key: value}})


def test_radar_is_off_by_default_and_true_turns_it_on_with_its_defaults():
    env = gym.make("DriveSim-LaneKeep-v0", town="Town02", sensors=RADAR_ONLY)
    assert "radar" not in env.observation_space.spaces
    env.close()
    env = gym.make("DriveSim-LaneKeep-v0", town="Town02", sensors={**RADAR_ONLY, "radar": True})
    assert env.observation_space["radar"].shape == (1, RadarConfig().num_detections, 4)
    env.close()


def test_in_a_follow_episode_the_radar_sees_the_lead_at_its_gap_and_relative_speed():
    sensors = {**RADAR_ONLY, "radar": {"enabled": True, "num_detections": 256}}
    env = gym.make("DriveSim-Follow-v0", town="Town01", start=3, sensors=sensors)
    assert env.observation_space["radar"].shape == (1, 256, 4)
    env.reset(seed=100)
    expert = ScriptedExpert(env)
    checked = 0
    for t in range(120):
        obs, *_ = env.step(expert.act())
        labels = step_labels(env.unwrapped)
        gap, rel = float(labels["lead_distance"][0]), float(labels["lead_relative_speed"][0])
        det = obs["radar"][0]
        ahead = det[(det[:, RANGE] > 0) & (det[:, AZIMUTH].abs() < 0.03) & (det[:, ALTITUDE] > 0.0)]
        if t % 20 == 19 and gap < 30.0:
            assert len(ahead) > 0, f"step {t}: no detection straight ahead of a lead {gap:.1f} m away"
            assert abs(float(ahead[:, RANGE].min()) - gap) < 3.0  # the sensor sits behind the front bumper
            assert torch.allclose(ahead[:, VELOCITY], torch.full((len(ahead),), rel), atol=0.1)
            checked += 1
    assert checked >= 4
    env.close()


def test_the_readme_overlay_puts_a_detection_where_the_camera_sees_its_point():
    """A detection straight ahead at the camera's height lands on the picture's centre, red when
    closing in; one behind the camera is not drawn."""
    import numpy as np

    from drivesim.sensors.config import RadarConfig, RGBConfig
    from drivesim.cli.readme_pictures import radar_overlay

    rgb_cfg, radar_cfg = RGBConfig(width=64, height=48), RadarConfig()
    rise = rgb_cfg.mount_xyz[2] - radar_cfg.mount_xyz[2]
    forward = 20.0 - (radar_cfg.mount_xyz[0] - rgb_cfg.mount_xyz[0])  # 20 m ahead of the camera
    r = math.hypot(forward, rise)
    detections = np.array([[r, 0.0, math.atan2(rise, forward), -5.0], [5.0, math.pi, 0.0, 3.0], [0.0, 0.0, 0.0, 0.0]])
    out = radar_overlay(np.zeros((48, 64, 3), np.uint8), detections, rgb_cfg, radar_cfg)
    assert out[24, 32, 0] == 255 and out[24, 32, 2] < 200  # red-ish at the centre
    assert out.sum(-1).astype(bool).sum() < 30  # one small dot only
