"""LiDAR intensity and class labels: extra columns that leave the points unchanged, labels that
agree with where the points are, and CARLA's intensity form."""
import gymnasium as gym
import numpy as np
import pytest
import torch

import drivesim  # noqa: F401
from drivesim.evaluation import NO_SENSORS
from drivesim.expert import ScriptedExpert
from drivesim.sensors.config import LidarConfig
from drivesim.sensors.lidar_sensor import ATTENUATION_PER_M, REFLECTANCE
from drivesim.sensors.semantic import CLASS_ID, CLASSES

LIDAR = {"enabled": True, "num_points": 2048, "noise_std_m": 0.02, "dropoff_prob": 0.1}


def test_point_columns_follow_the_switches():
    assert LidarConfig().point_columns() == ["x", "y", "z"]
    assert LidarConfig(intensity=True).point_columns() == ["x", "y", "z", "intensity"]
    assert LidarConfig(intensity=True, labels=True).point_columns() == ["x", "y", "z", "intensity", "label"]
    assert set(REFLECTANCE) == set(CLASSES)


@pytest.fixture(scope="module")
def clouds():
    """The same Follow drive (expert, seed 0) with the plain and the labelled LiDAR."""
    out = []
    for extra in ({}, {"intensity": True, "labels": True}):
        env = gym.make("DriveSim-Follow-v0", town="Town01", start=1,
                       sensors={**NO_SENSORS, "lidar": {**LIDAR, **extra}})
        obs, _ = env.reset(seed=0)
        expert = ScriptedExpert(env.unwrapped)
        for _ in range(30):
            obs, _, _, _, info = env.step(expert.act())
        out.append((env.observation_space["lidar"].shape, obs["lidar"][0].numpy(), float(info["distance_gap"][0])))
        env.close()
    return out


@pytest.mark.slow
def test_extra_columns_leave_the_points_unchanged(clouds):
    (plain_space, plain, _), (space, labelled, _) = clouds
    assert plain_space == (1, 2048, 3) and space == (1, 2048, 5)
    np.testing.assert_array_equal(labelled[:, :3], plain)  # same draws, same ring: the same points


@pytest.mark.slow
def test_labels_agree_with_the_points_and_intensity_has_carlas_form(clouds):
    _, cloud, gap = clouds[1]
    xyz, intensity, label = cloud[:, :3], cloud[:, 3], cloud[:, 4].astype(int)
    names = {CLASSES[k] for k in np.unique(label)}
    assert {"road", "sidewalk", "building", "vehicle"} <= names and "sky" not in names
    road = label == CLASS_ID["road"]
    assert np.abs(xyz[road, 2]).max() < 0.15  # the road is the ground plane of the ego frame
    building = label == CLASS_ID["building"]
    assert xyz[building, 2].max() > 3.0  # walls rise above the car
    # the lead car: vehicle points straight ahead, between its rear bumper and a car length on
    ahead = (label == CLASS_ID["vehicle"]) & (np.abs(xyz[:, 1]) < 1.2) & (xyz[:, 0] > 0)
    assert ahead.sum() >= 5
    front = 2.25  # the ego's front bumper ahead of its rear axle, as the gap is measured
    assert gap + front - 0.5 < np.median(xyz[ahead, 0]) < gap + front + 4.5
    reflectance = np.array([REFLECTANCE[c] for c in CLASSES])[label]
    distance = np.linalg.norm(xyz - np.array(LidarConfig().mount_xyz), axis=1)
    np.testing.assert_allclose(intensity, reflectance * np.exp(-ATTENUATION_PER_M * distance), rtol=1e-5, atol=1e-6)
    assert torch.as_tensor(cloud).isfinite().all()
