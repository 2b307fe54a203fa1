"""The town tasks: API conformance, determinism, infractions, bad input, adapters."""
import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env

import drivesim  # noqa: F401
from drivesim.evaluation import NO_SENSORS, expert_policy
from drivesim.sensors.config import StateConfig
from drivesim.vec_env import RslRlVecEnv, make_cpu_vector_env
from drivesim.wrappers import SingleEnvNumpyWrapper
from scenes import OBSTACLE_KINDS

SMALL = {"rgb": {"width": 48, "height": 48}, "depth": {"width": 48, "height": 48},
         "lidar": {"num_points": 256, "ring_width": 32, "ring_height": 16, "horizontal_resolution_deg": 4.0}}



@pytest.mark.parametrize("env_id", ["DriveSim-LaneKeep-v0", pytest.param("DriveSim-Follow-v0", marks=pytest.mark.slow)])
def test_check_env_passes_on_the_single_env_wrapper(env_id):
    env = SingleEnvNumpyWrapper(gym.make(env_id, town="Town02", sensors=SMALL))
    check_env(env, skip_render_check=True)
    obs, info = env.reset(seed=1)
    assert set(obs) == {"rgb", "depth", "lidar", "state"}
    assert obs["rgb"].dtype == np.uint8 and obs["lidar"].shape == (256, 3)
    obs, reward, terminated, truncated, info = env.step(np.zeros(2, np.float32))
    for key in ("route_completion", "collision_vehicle", "collision_static", "num_lane_invasions", "off_road",
                "lateral_error", "speed", "driving_score"):
        assert key in info, key
    assert any(k.startswith("reward_") for k in info)
    terms = sum(v for k, v in info.items() if k.startswith("reward_"))
    assert reward == pytest.approx(terms, abs=1e-5)
    if env_id == "DriveSim-Follow-v0":
        assert {"time_gap", "distance_gap", "in_safe_band"} <= set(info)
    env.close()


@pytest.mark.slow
def test_different_seeds_spawn_different_traffic():
    env = gym.make("DriveSim-LaneKeep-v0", town="Town01", traffic_density=6.0, sensors=NO_SENSORS)
    env.reset(seed=0)
    a = env.unwrapped.traffic.lane.clone()
    env.reset(seed=1)
    assert not torch.equal(a, env.unwrapped.traffic.lane)
    env.reset(seed=0)
    assert torch.equal(a, env.unwrapped.traffic.lane)
    env.close()


def _place_ego(env, xy, yaw):
    u = env.unwrapped
    u.vehicle.state[:, 0:2] = torch.as_tensor(xy, dtype=torch.float32)
    u.vehicle.state[:, 2] = float(yaw)
    u._apply_vehicle_pose()
    u._locate_ego()


def test_driving_into_a_parked_car_is_a_static_collision_and_terminates():
    env = gym.make("DriveSim-LaneKeep-v0", town="Town02", traffic_density=0.0, sensors=NO_SENSORS)
    env.reset(seed=0)
    u = env.unwrapped
    obst = u.town.obstacles
    # a parked car with a free stretch of shoulder behind it
    for k in obst.of_kind("parked_car"):
        c, yaw = obst.center[k, :2], obst.yaw[k]
        heading = np.array([np.cos(yaw), np.sin(yaw)])
        others = np.delete(obst.center[:, :2], k, axis=0)
        if np.linalg.norm(others - (c - 8.0 * heading), axis=1).min() > 7.0:
            break
    _place_ego(env, c - 9.0 * heading, yaw)  # rear axle 9 m behind the parked car's centre, on the shoulder
    for step in range(60):
        _, _, terminated, _, info = env.step(torch.tensor([[0.0, 0.5]]))
        if info["collision_static"].item():
            break
    assert info["collision_static"].item() and terminated.item()
    assert info["num_collisions_static"].item() == 1 and not info["success"].item()
    assert info["driving_score"].item() == pytest.approx(0.65 * info["route_completion"].item(), rel=1e-5)
    assert step > 3  # it drove there
    env.close()


def test_progress_cannot_jump_to_a_later_part_of_the_route():
    """Town01 Start 3's route ends on the other lane of the road it starts on. Drifting onto that
    lane at the start must not count the route as nearly done (a reward hack a learner finds)."""
    env = gym.make("DriveSim-LaneKeep-v0", town="Town01", start=3, traffic_density=0.0, sensors=NO_SENSORS)
    env.reset(seed=0)
    route = env.unwrapped.town.start(3).route
    pts, s = route.points, route.s
    end_near_start = (s > 300.0) & (np.linalg.norm(pts - pts[0], axis=1) < 5.0)
    assert end_near_start.any(), "the route should come back past its start on the other lane"
    heading = env.unwrapped.town.start(3).yaw
    left = np.array([-np.sin(heading), np.cos(heading)])
    _place_ego(env, pts[0] + 3.0 * left, heading)
    _, _, _, _, info = env.step(torch.tensor([[0.0, 0.0]]))
    assert info["progress_m"].item() < 10.0 and info["route_completion"].item() < 0.05
    assert info["lateral_error"].item() > 2.5
    env.close()


def _mean_reward_at_speed(env, speed: float, steps: int = 30) -> float:
    """Mean LaneKeep reward over ``steps`` steps along the route with the speed held fixed."""
    from drivesim.world.vehicle import SPEED

    obs, _ = env.reset(seed=0)
    total = 0.0
    for _ in range(steps):
        env.unwrapped.vehicle.state[:, SPEED] = speed
        obs, reward, terminated, _, _ = env.step(expert_policy(obs, env))
        assert not terminated.item()
        total += reward.item()
    return total / steps


def test_speeding_earns_less_reward_than_the_target_speed():
    """The progress term is capped at the target speed's rate: at twice the target speed
    the agent must earn less per step (an uncapped progress reward made SAC speed)."""
    env = gym.make("DriveSim-LaneKeep-v0", town="Town01", start=1, traffic_density=0.0, sensors=NO_SENSORS)
    target = env.unwrapped.target_speed
    at_target = _mean_reward_at_speed(env, target)
    speeding = _mean_reward_at_speed(env, 2.0 * target)
    assert at_target > 0.8
    assert at_target > speeding + 0.2
    env.close()


def test_driving_onto_the_sidewalk_is_off_road():
    env = gym.make("DriveSim-LaneKeep-v0", town="Town01", traffic_density=0.0, sensors=NO_SENSORS)
    env.reset(seed=0)
    u = env.unwrapped
    spec = u.town.spec
    for step in range(100):
        _, _, terminated, _, info = env.step(torch.tensor([[-1.0, 0.6]]))  # hard right at speed
        if terminated.item():
            break
    assert info["off_road"].item() and terminated.item()
    dist = u.town.lanes.locate(u.ego_box()[0].numpy()).distance[0]
    assert dist > spec.lane_width / 2 + spec.shoulder_width  # past the curb
    env.close()


@pytest.mark.parametrize("kwargs, key", [
    ({"town": "Town09"}, "town"),
    ({"start": 5}, "start"),
    ({"start": "first"}, "start"),
    ({"traffic_density": -1.0}, "traffic_density"),
    ({"traffic": {"max_vehicles": -2}}, "traffic.max_vehicles"),
    ({"traffic": {"idm_speed": 3}}, "traffic.idm_speed"),
    ({"rewards": {"bogus": 1.0}}, "rewards.bogus"),
    ({"target_speed": 0.0}, "target_speed"),
    ({"sensors": {"lidar": {"channels": 0}}}, "sensors.lidar.channels"),
    ({"sensors": {"sonar": {}}}, "sensors.sonar"),
])
def test_bad_task_kwargs_are_rejected_with_the_key_named(kwargs, key):
    with pytest.raises(ValueError, match=key.replace(".", r"\.")):
        gym.make("DriveSim-LaneKeep-v0", **kwargs)


def test_follow_lead_distance_is_validated():
    with pytest.raises(ValueError, match="lead_distance"):
        gym.make("DriveSim-Follow-v0", lead_distance=2.0)


@pytest.mark.slow
def test_rsl_rl_vec_env_adapter_reports_timeouts_and_final_observation():
    venv = RslRlVecEnv("DriveSim-LaneKeep-v0", town="Town02", sensors=SMALL, max_episode_steps=5)
    obs = venv.get_observations()
    assert set(obs.keys()) == {"rgb", "depth", "lidar", "state"} and obs.batch_size == torch.Size([1])
    assert venv.num_actions == 2 and venv.num_envs == 1
    assert venv.state_layout == StateConfig().layout() and len(venv.state_layout) == obs["state"].shape[1]
    for t in range(5):
        obs, rew, dones, extras = venv.step(torch.zeros(1, 2))
    assert dones.tolist() == [1] and extras["time_outs"].tolist() == [True]
    assert "/episode/route_completion" in extras["log"]
    final = extras["final_observation"]
    assert not torch.equal(final["state"], obs["state"])  # obs is already the next episode's first
    assert venv.episode_length_buf.tolist() == [0]
    venv.close()


@pytest.mark.slow
def test_cpu_vector_env_runs_one_env_per_process():
    venv = make_cpu_vector_env("DriveSim-LaneKeep-v0", 2, asynchronous=True, town="Town02", sensors=NO_SENSORS)
    obs, info = venv.reset(seed=[3, 4])
    assert obs["state"].shape[0] == 2
    obs, rew, term, trunc, info = venv.step(np.zeros((2, 2), np.float32))
    assert rew.shape == (2,) and info["route_completion"].shape == (2,)
    venv.close()


@pytest.mark.parametrize("pedal, side", [(-1.0, "too_far"), (1.0, "too_close")])
def test_follow_splits_every_step_into_too_close_in_band_or_too_far(pedal, side):
    """Standing still while the lead drives off is too far (after ~5 s the stopped gap passes
    15 m); flooring it from 8 m behind the lead is too close, then a collision. The three shares are running means of the per-step flags and add to 1."""
    env = gym.make("DriveSim-Follow-v0", town="Town01", start=1, lead_distance=8.0, sensors=NO_SENSORS)
    env.reset(seed=0)
    close = band = 0
    for step in range(1, 241):
        *_, terminated, truncated, info = env.step(torch.tensor([[0.0, pedal]]))
        if bool(terminated) or bool(truncated):
            break
        close += int(info["gap_too_close"])
        band += int(info["in_safe_band"])
        shares = [float(info[k]) for k in ("too_close_fraction", "safe_band_fraction", "too_far_fraction")]
        assert shares[0] == pytest.approx(close / step) and shares[1] == pytest.approx(band / step)
        assert sum(shares) == pytest.approx(1.0)
    assert step > 10
    assert float(info[f"{side}_fraction"]) > 0.5
    env.close()
