"""Named cameras: extra colour views under their own observation keys, each with its own mount;
a view with the RGB camera's geometry sees exactly what the RGB camera sees."""
import gymnasium as gym
import pytest
import torch

import drivesim  # noqa: F401
from drivesim.evaluation import NO_SENSORS
from drivesim.sensors.suite import SensorSuiteConfig

SMALL = {"width": 48, "height": 32}


@pytest.mark.parametrize("views, key, message", [
    ({"Left": {}}, "sensors.cameras.views.Left", "lower case"),
    ({"lidar": {}}, "sensors.cameras.views.lidar", "sensor's observation key"),
    ({"left": {"fov": 60}}, "sensors.cameras.views.left.fov", "unknown key"),
    ({"left": {"width": 0}}, "sensors.cameras.views.left.width", "must be > 0"),
    ({"left": {"enabled": False}}, "sensors.cameras.views.left.enabled", "on while it is listed"),
    ({}, "sensors.cameras.views", "at least one view")])
def test_bad_views_are_refused_naming_the_key(views, key, message):
    with pytest.raises(ValueError, match=rf"^{key}: .*{message}"):
        SensorSuiteConfig.from_dict({"cameras": {"enabled": True, "views": views}})


def test_named_cameras_are_off_by_default():
    assert not SensorSuiteConfig.from_dict({}).cameras.enabled
    assert "cameras" not in SensorSuiteConfig.from_dict({}).enabled


@pytest.mark.slow
def test_views_are_observed_under_their_names_with_their_own_mounts():
    views = {"twin": dict(SMALL), "left": {**SMALL, "mount_rpy_deg": [0, 0, 90]},
             "rear": {**SMALL, "mount_xyz": [-1.0, 0.0, 1.6], "mount_rpy_deg": [0, 0, 180]}}
    env = gym.make("DriveSim-LaneKeep-v0", town="Town01", start=1, traffic_density=0.0, sensors={
        **NO_SENSORS, "rgb": {"enabled": True, **SMALL}, "cameras": {"enabled": True, "views": views}})
    assert set(env.observation_space.spaces) == {"rgb", "twin", "left", "rear", "state"}
    assert env.observation_space["left"].shape == (1, 32, 48, 3)
    obs, _ = env.reset(seed=0)
    for _ in range(5):
        obs, *_ = env.step(torch.tensor([[0.0, 0.5]]))
    env.close()
    assert obs["left"].dtype == torch.uint8 and obs["rear"].shape == (1, 32, 48, 3)
    assert torch.equal(obs["twin"], obs["rgb"])  # the RGB camera's geometry: the same picture
    for name in ("left", "rear"):
        assert (obs[name].float() - obs["rgb"].float()).abs().mean() > 5.0, name  # another direction
