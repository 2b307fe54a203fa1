"""The depth shaders' ``DepthMap`` is the metric depth of the camera's gbuffer position.

The env reads depth from the ``rgbd`` (forward camera) and ``depth`` (stand-alone depth
camera) packs' composite passes. Each camera also holds its gbuffer ``Position`` picture,
so the reference comes from the very same rendered frame (a town with traffic: road,
buildings, cars, sky).
"""
import gymnasium as gym
import numpy as np
import pytest
import torch

import drivesim  # noqa: F401
from drivesim.maniskill_adapter import read_cpu_picture
from drivesim.sensors.shader_packs import NO_SURFACE_DEPTH
from drivesim.sensors.textures import DEPTH_MAP, POSITION

# depth at another resolution than RGB: one rgbd camera and one stand-alone depth camera
SENSORS = {"rgb": {"width": 64, "height": 64}, "depth": {"width": 48, "height": 40, "far": 120.0},
           "lidar": False, "state": False}


@pytest.fixture(scope="module")
def frames():
    env = gym.make("DriveSim-LaneKeep-v0", town="Town02", start=3, traffic_density=12.0, sensors=SENSORS)
    env.reset(seed=4)
    base = env.unwrapped
    out = []
    for step in range(30):
        obs, *_ = env.step(torch.tensor([[0.05, 0.6]]))
        if step % 10 == 9:
            pics = {}
            for name in ("front", "front_depth"):
                cam = base._sensors[name]
                pics[name] = {t: read_cpu_picture(cam, t) for t in (POSITION, DEPTH_MAP)}
            out.append((pics, obs["depth"][0].numpy()))
    env.close()
    return out


@pytest.mark.parametrize("camera", ["front", "front_depth"])
def test_depth_map_is_metric_depth_of_the_position_image(frames, camera):
    for pics, _ in frames:
        pos, depth = pics[camera]["Position"], pics[camera]["DepthMap"]
        assert depth.shape == pos.shape[:2] and depth.dtype == np.float32
        hit = (pos[..., 3] > 0.5) & (pos[..., 2] < 0)
        assert hit.any() and (~hit).any()  # road and sky
        np.testing.assert_array_equal(depth[hit], -pos[..., 2][hit])
        assert np.all(depth[~hit] == np.float32(NO_SURFACE_DEPTH))


def test_depth_observation_reads_the_far_plane_where_nothing_was_hit(frames):
    for pics, obs_depth in frames:
        pos = pics["front_depth"]["Position"]
        hit = (pos[..., 3] > 0.5) & (pos[..., 2] < 0)
        np.testing.assert_array_equal(obs_depth[hit], -pos[..., 2][hit])
        assert np.all(obs_depth[~hit] == 120.0)
