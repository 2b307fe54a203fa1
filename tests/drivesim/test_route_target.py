"""The ``target`` route signal: the leaderboard's sparse plan point ahead and the command, with
no lane geometry in the state vector."""
import gymnasium as gym
import numpy as np
import pytest
import torch

from drivesim.evaluation import NO_SENSORS
from drivesim.expert import ScriptedExpert
from drivesim.roads.route_plan import plan_points
from drivesim.sensors.config import StateConfig
from scenes.presets import load_town

TARGET_STATE = {**NO_SENSORS, "state": {"route": "target"}}
COMMAND_STATE = {**NO_SENSORS, "state": {"route": "command"}}


def test_target_layout_is_a_point_and_the_command():
    cfg = StateConfig(route="target")
    assert cfg.layout() == ["speed", "steering", "acceleration", "target_x", "target_y", "command_follow",
                            "command_left", "command_straight", "command_right", "junction_distance"]
    assert cfg.dim == 10 and not cfg.privileged


def test_the_plan_is_sparse_and_keeps_junction_entries_and_exits():
    route = load_town("Town01").starts[3].route  # left, straight and right turns
    xy, s = plan_points(route.points, route.s, route.junctions(), 50.0)
    junction_marks = {round(v, 3) for s_in, s_out, _ in route.junctions() for v in (s_in, s_out)}
    assert junction_marks <= set(np.round(s, 3).tolist())
    assert s[-1] == pytest.approx(route.length) and np.all(np.diff(s) > 0)
    assert len(s) <= route.length / 50.0 + 2 * len(route.junctions()) + 1
    gaps = np.diff(np.concatenate([[0.0], s]))
    assert gaps.max() <= 50.0 + 1e-6  # never more than a spacing without a point
    on_route, lateral = route.project(xy)
    assert np.abs(lateral).max() < 0.05 and on_route == pytest.approx(s, abs=0.05)


def _drive(sensors: dict, steps: int) -> list[tuple[torch.Tensor, torch.Tensor]]:
    """(state vector, vehicle state) of each step of the expert on Town01 Start 4."""
    env = gym.make("DriveSim-LaneKeep-v0", town="Town01", start=4, traffic_density=0.0, sensors=sensors)
    obs, _ = env.reset(seed=0)
    expert = ScriptedExpert(env.unwrapped)
    out = []
    for _ in range(steps):
        out.append((obs["state"][0].clone(), env.unwrapped.vehicle.state[0].clone()))
        obs, *_ = env.step(expert.act())
    plan = env.unwrapped.route.plan
    env.close()
    return out, plan


@pytest.mark.slow
def test_the_target_is_a_plan_point_held_until_passed_and_carries_no_lane_geometry():
    """Driving through three junctions, the target, taken back to the world frame, is always one
    of the sparse plan's points and moves forward only when the car comes within the minimum
    distance: it never follows the lane between them (dense waypoints would move every step).
    The rest of the vector is the command mode's, entry for entry."""
    steps = 700
    target_run, plan = _drive(TARGET_STATE, steps)
    command_run, _ = _drive(COMMAND_STATE, steps)
    plan_xy = plan.xy[0].numpy()
    visited = []
    for (vec, veh), (cmd_vec, _) in zip(target_run, command_run):
        assert torch.equal(vec[:3], cmd_vec[:3]) and torch.equal(vec[5:], cmd_vec[3:])
        x, y = float(vec[3]), float(vec[4])
        c, s = np.cos(float(veh[2])), np.sin(float(veh[2]))
        world = np.array([float(veh[0]) + c * x - s * y, float(veh[1]) + s * x + c * y])
        index = int(np.linalg.norm(plan_xy - world, axis=1).argmin())
        assert np.linalg.norm(plan_xy[index] - world) < 1e-3, world  # a plan point, nothing between
        if not visited or visited[-1] != index:
            visited.append(index)
    assert visited == sorted(visited) and len(visited) >= 5  # forward through the plan, point by point
    assert len(visited) < steps / 20  # piecewise constant: held for many steps each


def test_gps_noise_is_drawn_from_the_reset_seed():
    noisy = {**NO_SENSORS, "state": {"route": "target", "target_noise_m": 2.0}}
    runs = []
    for sensors in (noisy, noisy, TARGET_STATE):
        env = gym.make("DriveSim-LaneKeep-v0", town="Town02", start=1, traffic_density=0.0, sensors=sensors)
        obs, _ = env.reset(seed=3)
        states = [obs["state"][0, 3:5].clone()]
        for _ in range(30):
            obs, *_ = env.step(torch.tensor([[0.0, 0.3]]))
            states.append(obs["state"][0, 3:5].clone())
        env.close()
        runs.append(torch.stack(states))
    assert torch.equal(runs[0], runs[1])
    error = (runs[0] - runs[2]).norm(dim=1)
    assert 0.5 < float(error.mean()) < 5.0  # about 2 m per axis: a mean offset of ~2.5 m


@pytest.mark.parametrize("key, value, message", [("target_min_ahead_m", 60.0, "target_spacing_m"),
                                                 ("target_spacing_m", 1.0, ">= 5"),
                                                 ("target_noise_m", -1.0, ">= 0")])
def test_bad_target_settings_are_refused_naming_the_key(key, value, message):
    from scenes.configtools import from_dict

    with pytest.raises(ValueError, match=f"sensors.state.{key}: .*{message}"):
        from_dict(StateConfig, {"route": "target", key: value}, "sensors.state")
