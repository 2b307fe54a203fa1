"""The shader packs' composite passes compute what the torch reference computes.

The env reads LiDAR cells (inverse depth, range, cell planarity) and metric depth from the
``lidar`` / ``rgbd`` / ``depth`` packs' composite passes; the same camera also holds its
gbuffer ``Position`` picture, from which ``ring_cells`` and the depth definition give the
reference on the very same rendered frame (a town with traffic: edges, sky, cars).
"""
import gymnasium as gym
import numpy as np
import pytest
import torch

import drivesim  # noqa: F401
from drivesim.sensors.lidar import ring_cells

SENSORS = {"rgb": {"width": 64, "height": 64}, "depth": {"width": 64, "height": 64}, "state": False}


def _pictures(env, name: str) -> dict[str, np.ndarray]:
    cam = env.unwrapped._sensors[name].camera._render_cameras[0]
    return {t: cam.get_picture(t) for t in cam.get_picture_names() if t != "GbufferDepth"}


@pytest.fixture(scope="module")
def frames():
    env = gym.make("DriveSim-LaneKeep-v0", town="Town02", start=3, traffic_density=12.0, sensors=SENSORS)
    env.reset(seed=4)
    names = list(env.unwrapped._sensors)
    out = []
    for step in range(30):
        env.step(torch.tensor([[0.05, 0.6]]))
        if step % 10 == 9:
            out.append({n: _pictures(env, n) for n in names})
    env.close()
    return out


def test_lidar_cells_match_the_torch_reference(frames):
    planar_cells_seen = 0
    for frame in frames:
        for name, pics in frame.items():
            if not name.startswith("lidar_"):
                continue
            shader = torch.from_numpy(pics["LidarCell"])
            ref = ring_cells(torch.from_numpy(pics["Position"]))
            hit = ref[..., 0] > 0
            assert torch.equal(shader[..., 0] > 0, hit), name
            torch.testing.assert_close(shader[..., :2], ref[..., :2], rtol=1e-6, atol=0.0)
            # planarity compares float sums against a tolerance: allow a rare borderline cell
            disagree = (shader[..., 2] != ref[..., 2]).sum().item()
            assert disagree <= 2, f"{name}: {disagree} cells differ in planarity"
            planar_cells_seen += int(ref[..., 2].sum())
            assert torch.all(shader[..., 3] == 1.0)
    assert planar_cells_seen > 1000  # the frames do contain ground and walls


def test_depth_map_is_metric_depth_of_the_position_image(frames):
    from drivesim.sensors.shader_packs import NO_SURFACE_DEPTH
    for frame in frames:
        pics = frame["front"]
        pos, depth = pics["Position"], pics["DepthMap"]
        assert depth.shape == pos.shape[:2] and depth.dtype == np.float32
        hit = (pos[..., 3] > 0.5) & (pos[..., 2] < 0)
        assert hit.any() and (~hit).any()  # road and sky
        np.testing.assert_array_equal(depth[hit], -pos[..., 2][hit])
        assert np.all(depth[~hit] == np.float32(NO_SURFACE_DEPTH))
