"""DriveSimBaseEnv with real SAPIEN rendering (lavapipe): sensor truth, API, determinism."""
import math

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env
from mani_skill.vector.wrappers.gymnasium import ManiSkillVectorEnv

import drivesim.envs  # noqa: F401  (registers the env ids)
from drivesim.sensors.lidar import channel_elevations_deg
from drivesim.wrappers import SingleEnvNumpyWrapper

LIDAR = (1.35, 0.0, 1.9)  # default mount
FRONT = (2.0, 0.0, 1.6)   # default RGB/depth mount
SMALL = {"rgb": {"width": 64, "height": 64}, "depth": {"width": 64, "height": 64},
         "lidar": {"ring_width": 96, "ring_height": 32, "num_points": 1024}}


def wall(axis: int, face: float, normal_sign: float, half_len: float = 60.0) -> dict:
    """A 20 m tall wall whose near face lies at coordinate ``face`` along ``axis``."""
    centre = [0.0, 0.0, 10.0]
    centre[axis] = face + normal_sign * 0.5
    half = [half_len, half_len, 10.0]
    half[axis] = 0.5
    return {"center": centre, "half_size": half}


@pytest.fixture(scope="module")
def walls_env():
    boxes = [wall(0, FRONT[0] + 40.0, +1),      # front: 40 m from the camera
             wall(0, LIDAR[0] - 10.0, -1),      # behind: 10 m from the LiDAR
             wall(1, LIDAR[1] + 45.0, +1),      # left: 45 m from the LiDAR
             {"center": [14.0, -8.0, 2.0], "half_size": [3.0, 0.5, 2.0], "yaw_deg": 30.0}]  # slanted
    env = gym.make("DriveSim-Empty-v0", num_envs=1, world={"boxes": boxes},
                   sensors={"rgb": {"width": 128, "height": 128}, "depth": {"width": 128, "height": 128},
                            "lidar": {"num_points": 4096}})
    obs, _ = env.reset(seed=0)
    yield env, obs
    env.close()


def test_observation_keys_shapes_dtypes(walls_env):
    env, obs = walls_env
    assert set(obs) == {"rgb", "depth", "lidar", "state"}
    assert obs["rgb"].shape == (1, 128, 128, 3) and obs["rgb"].dtype == torch.uint8
    assert obs["depth"].shape == (1, 128, 128) and obs["depth"].dtype == torch.float32
    assert obs["lidar"].shape == (1, 4096, 3) and obs["lidar"].dtype == torch.float32
    assert obs["state"].shape == (1, 23) and obs["state"].dtype == torch.float32
    assert env.unwrapped.single_observation_space["rgb"].shape == (128, 128, 3)
    # one shared front camera for RGB + depth, four ring cameras
    assert sorted(env.unwrapped._sensors) == ["front", "lidar_0", "lidar_1", "lidar_2", "lidar_3"]


def test_depth_is_metric_beyond_32m(walls_env):
    _, obs = walls_env
    d = obs["depth"][0]
    centre = d[45:60, 56:72]  # above the horizon, below the wall top
    assert torch.allclose(centre, torch.tensor(40.0), atol=0.01), centre
    assert float(d.max()) == pytest.approx(300.0)  # sky reads far
    assert obs["rgb"][0].float().std() > 5  # a real picture, not a blank


def test_lidar_points_lie_on_walls_at_10m_and_45m(walls_env):
    _, obs = walls_env
    p = obs["lidar"][0]
    back = p[(p[:, 0] < LIDAR[0] - 9.0) & (p[:, 1] < 40.0) & (p[:, 2] > 0.1)]
    left = p[(p[:, 1] > 44.0) & (p[:, 0] > LIDAR[0] - 9.0) & (p[:, 2] > 0.1)]
    assert len(back) > 200 and len(left) > 20
    assert (back[:, 0] - (LIDAR[0] - 10.0)).abs().max() < 0.02
    assert (left[:, 1] - 45.0).abs().max() < 0.02
    rng = (p - torch.tensor(LIDAR)).norm(dim=1)
    assert float(rng.max()) <= 50.0 + 1e-3


def test_depth_and_lidar_agree_on_the_same_surface(walls_env):
    env, obs = walls_env
    cfg = env.unwrapped.sensor_cfg.depth
    p = obs["lidar"][0].double()
    rel = p - torch.tensor(FRONT, dtype=torch.float64)
    fwd, left, up = rel[:, 0], rel[:, 1], rel[:, 2]
    f = (cfg.height / 2) / math.tan(math.radians(cfg.fov_deg) / 2)
    u = cfg.width / 2 - f * left / fwd - 0.5
    v = cfg.height / 2 - f * up / fwd - 0.5
    inside = (fwd > 1) & (u > 1) & (u < cfg.width - 2) & (v > 1) & (v < cfg.height - 2) & (p[:, 2] > 0.2)
    u, v, fwd = u[inside], v[inside], fwd[inside]
    inv = 1.0 / obs["depth"][0].double()
    # Skip pixels within 4 px of a depth step: the LiDAR sits 0.65 m behind and 0.3 m
    # above the camera, so near silhouettes each sees surfaces the other cannot.
    win_max = torch.nn.functional.max_pool2d(inv[None, None], 9, 1, 4)[0, 0]
    win_min = -torch.nn.functional.max_pool2d(-inv[None, None], 9, 1, 4)[0, 0]
    c0, r0 = u.floor().long(), v.floor().long()
    fc, fr = u - c0, v - r0
    corners = torch.stack([inv[r0, c0], inv[r0, c0 + 1], inv[r0 + 1, c0], inv[r0 + 1, c0 + 1]], -1)
    same = (win_max[r0, c0] / win_min[r0, c0]) < 1.15
    depth_img = 1.0 / ((1 - fr) * (1 - fc) * corners[:, 0] + (1 - fr) * fc * corners[:, 1]
                       + fr * (1 - fc) * corners[:, 2] + fr * fc * corners[:, 3])
    slanted = same & (depth_img < 30.0)  # on the yawed box, whose depth varies across it
    assert int(slanted.sum()) > 20 and int(same.sum()) > 100
    err = (depth_img[same] - fwd[same]).abs()
    assert float(err.max()) < 0.02, float(err.max())


@pytest.fixture(scope="module")
def ground_env():
    env = gym.make("DriveSim-Empty-v0", num_envs=1,
                   sensors={"rgb": False, "depth": None, "lidar": {"num_points": 8192}})
    obs, _ = env.reset(seed=0)
    yield env, obs
    env.close()


def test_unused_sensors_create_no_cameras(ground_env):
    env, obs = ground_env
    assert set(obs) == {"lidar", "state"}
    assert sorted(env.unwrapped._sensors) == ["lidar_0", "lidar_1", "lidar_2", "lidar_3"]


def test_sensors_do_not_see_the_ego_body(ground_env):
    env, obs = ground_env
    v = env.unwrapped.vehicle_cfg
    p = obs["lidar"][0]
    # the -30 deg beams would hit the 1.5 m roof 0.7 m from the mount if the body were visible
    inside = ((p[:, 0] > -v.rear_overhang) & (p[:, 0] < v.length - v.rear_overhang)
              & (p[:, 1].abs() < v.width / 2) & (p[:, 2] > 0.05))
    assert int(inside.sum()) == 0
    assert float((p[:, :2] - torch.tensor(LIDAR[:2])).norm(dim=1).min()) > 3.0  # 1.9 m / tan 30


def test_beam_elevations_on_flat_ground_match_channels(ground_env):
    env, obs = ground_env
    p = obs["lidar"][0].double()
    assert p.shape == (8192, 3)
    assert p[:, 2].abs().max() < 0.01
    rel = p - torch.tensor(LIDAR, dtype=torch.float64)
    elev = torch.rad2deg(torch.atan2(rel[:, 2], rel[:, :2].norm(dim=1)))
    channels = channel_elevations_deg(env.unwrapped.sensor_cfg.lidar)
    nearest = (elev[:, None] - channels[None]).abs().min(dim=1)
    assert float(nearest.values.max()) < 0.05
    reach = {round(e, 4) for e in channels.tolist() if e < 0 and LIDAR[2] / math.sin(math.radians(-e)) <= 50}
    assert {round(e, 4) for e in channels[nearest.indices].tolist()} == reach


@pytest.fixture(scope="module")
def noisy_env():
    sensors = {**SMALL, "lidar": {**SMALL["lidar"], "noise_std_m": 0.05, "dropoff_prob": 0.2}}
    env = gym.make("DriveSim-Empty-v0", num_envs=1, sensors=sensors, render_mode="rgb_array",
                   world={"boxes": [{"center": [15.0, 2.0, 1.0], "half_size": [1.0, 1.0, 1.0]}]})
    yield env
    env.close()


def rollout(env, seed, steps=3):
    obs, _ = env.reset(seed=seed)
    frames = [obs]
    for i in range(steps):
        obs, *_ = env.step(torch.tensor([0.3 * (i % 2), 1.0]))
        frames.append(obs)
    return frames


def test_same_seed_same_observations(noisy_env):
    a, b = rollout(noisy_env, 7), rollout(noisy_env, 7)
    for fa, fb in zip(a, b):
        for key in fa:
            assert torch.equal(fa[key], fb[key]), key
    c = rollout(noisy_env, 8)
    assert not torch.equal(a[-1]["lidar"], c[-1]["lidar"])  # noise follows the seed


def test_chase_camera_shows_the_ego(noisy_env):
    noisy_env.reset(seed=0)
    frame = noisy_env.render()
    assert frame.shape == (1, 384, 512, 3) and frame.dtype == torch.uint8
    f = frame[0].int()
    blue = (f[..., 2] > f[..., 0] + 60) & (f[..., 2] > f[..., 1] + 30)  # the ego's paint
    assert int(blue[200:, 156:356].sum()) > 2000  # below the centre, in the middle
    obs, *_ = noisy_env.step(torch.tensor([0.0, 0.0]))  # still hidden from the sensors
    assert not bool(((obs["rgb"][0, 48:, :, 2].int() - obs["rgb"][0, 48:, :, 0].int()) > 60).any())


def test_nan_action_raises_before_stepping(noisy_env):
    noisy_env.reset(seed=0)
    before = noisy_env.unwrapped.vehicle.state.clone()
    steps = int(noisy_env.unwrapped.elapsed_steps[0])
    for bad in ([math.nan, 0.0], [0.0, math.inf]):
        with pytest.raises(ValueError, match="NaN or inf"):
            noisy_env.step(torch.tensor(bad))
    with pytest.raises(ValueError, match="shape"):
        noisy_env.step(torch.zeros(3))
    with pytest.raises(ValueError, match="numeric"):
        noisy_env.step(["left", "fast"])
    assert torch.equal(noisy_env.unwrapped.vehicle.state, before)
    assert int(noisy_env.unwrapped.elapsed_steps[0]) == steps


def test_out_of_range_actions_are_clipped_and_counted(noisy_env):
    noisy_env.reset(seed=0)
    _, _, _, _, info = noisy_env.step(torch.tensor([3.0, 0.5]))
    assert bool(info["action_clipped"][0]) and int(info["num_clipped_actions"][0]) == 1
    steer_after_clip = float(info["steer"][0])
    _, _, _, _, info = noisy_env.step(torch.tensor([0.5, 0.5]))
    assert not bool(info["action_clipped"][0]) and int(info["num_clipped_actions"][0]) == 1
    _, _, _, _, info = noisy_env.step(torch.tensor([-2.0, -7.0]))
    assert int(info["num_clipped_actions"][0]) == 2
    noisy_env.reset(seed=0)
    noisy_env.step(torch.tensor([1.0, 0.5]))
    # clipping to 1 behaves exactly like sending 1
    assert float(noisy_env.unwrapped.vehicle.state[0, 4]) == pytest.approx(steer_after_clip)


def test_waypoints_in_ego_frame_follow_the_route(noisy_env):
    obs, _ = noisy_env.reset(seed=0)
    wp = obs["state"][0, 3:].view(-1, 2)
    assert torch.allclose(wp[:, 1], torch.zeros(10), atol=1e-5)  # straight ahead
    assert torch.allclose(wp[:, 0], 2.0 * torch.arange(1, 11).float(), atol=1e-4)
    for _ in range(10):
        obs, *_ = noisy_env.step(torch.tensor([0.0, 1.0]))
    speed = float(obs["state"][0, 0])
    assert speed > 1.0
    wp = obs["state"][0, 3:].view(-1, 2)
    assert 0.0 < float(wp[0, 0]) <= 2.0 + 1e-4  # the next waypoint is just ahead


def test_check_env_accepts_the_numpy_wrapper():
    env = SingleEnvNumpyWrapper(gym.make("DriveSim-Empty-v0", num_envs=1, sensors=SMALL))
    check_env(env, skip_render_check=True)
    obs, info = env.reset(seed=3)
    assert obs["rgb"].shape == (64, 64, 3) and obs["lidar"].shape == (1024, 3)
    obs, reward, terminated, truncated, info = env.step(np.array([0.0, 0.5], dtype=np.float32))
    assert isinstance(reward, float) and isinstance(terminated, bool) and isinstance(truncated, bool)
    assert env.observation_space.contains(obs)
    env.close()


def test_vector_env_and_partial_reset():
    venv = ManiSkillVectorEnv(gym.make("DriveSim-Empty-v0", num_envs=1, sensors={"rgb": False, "depth": False,
                                                                                 "lidar": False}),
                              auto_reset=True, ignore_terminations=False)
    obs, _ = venv.reset(seed=1)
    for _ in range(5):
        obs, rew, term, trunc, info = venv.step(torch.tensor([[0.0, 1.0]]))
    assert obs["state"].shape == (1, 23) and float(obs["state"][0, 0]) > 0
    obs, _ = venv.reset(options={"env_idx": torch.tensor([0])})
    assert float(obs["state"][0, 0]) == 0.0
    assert float(venv.unwrapped.vehicle.state[0, 0]) == 0.0
    venv.close()


def test_bad_kwargs_fail_before_any_scene_is_built(monkeypatch):
    from mani_skill.envs.sapien_env import BaseEnv

    def no_build(*a, **k):
        raise AssertionError("scene construction started")

    monkeypatch.setattr(BaseEnv, "__init__", no_build)
    with pytest.raises(ValueError, match=r"^sensors\.lidar\.channels:"):
        gym.make("DriveSim-Empty-v0", sensors={"lidar": {"channels": 0}})
    with pytest.raises(ValueError, match=r"^world\.boxes\[0\]\.half_size:"):
        gym.make("DriveSim-Empty-v0", world={"boxes": [{"center": [0, 0, 0], "half_size": [1, 0, 1]}]})
    with pytest.raises(ValueError, match=r"^vehicle\.wheelbase:"):
        gym.make("DriveSim-Empty-v0", vehicle={"wheelbase": -1})
    with pytest.raises(ValueError, match=r"^sensor:"):
        gym.make("DriveSim-Empty-v0", sensor={})
    with pytest.raises(ValueError, match=r"^render_mode:"):
        gym.make("DriveSim-Empty-v0", render_mode="human")
    with pytest.raises(ValueError, match=r"^sim_config\.control_freq:"):
        gym.make("DriveSim-Empty-v0", sim_config={"control_freq": 10})
    for kwargs, key in (({"num_envs": 0}, "num_envs"), ({"num_envs": 1.5}, "num_envs"),
                        ({"sim_backend": "bogus"}, "sim_backend"), ({"max_episode_steps": 0}, "max_episode_steps"),
                        ({"max_episode_steps": -3}, "max_episode_steps")):
        with pytest.raises(ValueError, match=rf"^{key}: must be"):
            gym.make("DriveSim-LaneKeep-v0", **kwargs)


def test_state_roundtrip_restores_vehicle_and_pose():
    env = gym.make("DriveSim-Empty-v0", num_envs=1, sensors={"rgb": False, "depth": False, "lidar": False})
    base = env.unwrapped
    env.reset(seed=0)
    for _ in range(5):
        env.step(torch.tensor([0.5, 1.0]))
    flat, as_dict = base.get_state(), base.get_state_dict()
    vehicle, pose = base.vehicle.state.clone(), base.ego.pose.raw_pose.clone()
    for restore in (lambda: base.set_state(flat), lambda: base.set_state_dict(as_dict)):
        for _ in range(5):
            env.step(torch.tensor([-0.5, 1.0]))
        assert not torch.allclose(base.vehicle.state, vehicle)
        restore()
        assert torch.equal(base.vehicle.state, vehicle)
        assert torch.allclose(base.ego.pose.raw_pose, pose)
    env.close()


def test_depth_only_camera_with_pitched_mount():
    # positive pitch looks down: the optical axis from 1.6 m at -30 deg meets the ground
    # 1.6 / sin(30 deg) = 3.2 m away
    env = gym.make("DriveSim-Empty-v0", num_envs=1, sensors={
        "rgb": False, "lidar": False, "state": False,
        "depth": {"width": 33, "height": 33, "mount_xyz": [2.0, 0.0, 1.6], "mount_rpy_deg": [0, 30, 0]}})
    obs, _ = env.reset(seed=0)
    assert set(obs) == {"depth"} and sorted(env.unwrapped._sensors) == ["front_depth"]
    assert float(obs["depth"][0, 16, 16]) == pytest.approx(3.2, abs=0.01)
    env.close()
