"""The path-ahead labels: the recorded speeds and wheel angles give back the vehicle model's own
poses, a circle's path lies where geometry puts it, and only expert episodes have the labels."""
import math

import numpy as np
import pytest
import torch

from drivesim.dataset.path_labels import PATH_LABELS, derivable, ego_poses, path_labels, path_lateral
from drivesim.dataset.shards import label_names, read_episode, write_episode
from drivesim.world.vehicle import SPEED, STEER, X, Y, YAW, VehicleConfig, VehicleModel

LAYOUT = ["speed", "steering", "acceleration"]


def _drive(steps: int = 300, seed: int = 0):
    """Poses and recorded (speed, steering) of the vehicle model under a varying action."""
    cfg = VehicleConfig()
    car = VehicleModel(cfg, 1)
    car.reset(torch.tensor([0]), torch.tensor([[3.0, -2.0]]), torch.tensor([0.4]))
    gen = np.random.default_rng(seed)
    states = [car.state[0].clone()]
    steer, pedal = 0.0, 0.5
    for t in range(steps):
        if t % 25 == 0:
            steer, pedal = gen.uniform(-1, 1), gen.uniform(-0.4, 1.0)
        states.append(car.step(torch.tensor([[steer, pedal]], dtype=torch.float32))[0].clone())
    return cfg, torch.stack(states).double().numpy()


def test_the_recorded_speeds_and_wheel_angles_give_back_the_vehicle_models_poses():
    cfg, s = _drive()
    poses = ego_poses(s[:, SPEED], s[:, STEER], cfg.dt, cfg.wheelbase)
    # the model's poses in its first pose's frame
    c, n = math.cos(s[0, YAW]), math.sin(s[0, YAW])
    dx, dy = s[:, X] - s[0, X], s[:, Y] - s[0, Y]
    truth = np.stack([c * dx + n * dy, -n * dx + c * dy], 1)
    assert np.abs(poses[:, :2] - truth).max() < 1e-3  # float32 simulation against float64 replay
    assert np.abs(np.angle(np.exp(1j * (poses[:, 2] - (s[:, YAW] - s[0, YAW]))))).max() < 1e-4


def test_a_circles_path_lies_where_geometry_puts_it_and_goes_on_straight_past_the_end():
    radius, step = 20.0, 0.1
    theta = np.arange(0, 1.5, step / radius)  # 30 m of a left-hand circle
    poses = np.stack([radius * np.sin(theta), radius * (1 - np.cos(theta)), theta], 1)
    lateral = path_lateral(poses, (5.0, 10.0))
    for k, d in enumerate((5.0, 10.0)):
        assert lateral[0, k] == pytest.approx(radius * (1 - math.cos(d / radius)), abs=2e-3)
    # from the last pose the path is its heading straight on: no lateral offset
    assert np.abs(lateral[-1]).max() < 1e-9
    # a right-hand circle is the mirror
    mirror = poses * np.array([1.0, -1.0, -1.0])
    assert np.allclose(path_lateral(mirror, (5.0, 10.0)), -lateral)


def test_only_episodes_the_expert_drove_throughout_have_the_labels(tmp_path):
    cfg, s = _drive(60)
    state = s[:, [SPEED, STEER, 5]].astype(np.float32)
    meta = {"steps": len(state), "town": "Town01", "driver": "expert", "expert_driven_fraction": 1.0,
            "state_layout": LAYOUT, "vehicle": {"dt": cfg.dt, "wheelbase": cfg.wheelbase}}
    arrays = {"action": np.zeros((len(state), 2), np.float32)}
    expert = write_episode(tmp_path / "expert.h5", {"state": state}, arrays, {"speed": state[:, 0]}, meta)
    dagger = write_episode(tmp_path / "dagger.h5", {"state": state}, arrays, {"speed": state[:, 0]},
                           {**meta, "driver": "runs/bc.pt", "expert_driven_fraction": 0.5})
    labels = read_episode(expert)["labels"]
    assert set(PATH_LABELS) <= set(labels) and set(PATH_LABELS) <= set(label_names(expert))
    assert np.array_equal(labels["path_lateral_10m"], path_labels(state, meta)["path_lateral_10m"])
    assert labels["path_lateral_5m"].dtype == np.float32 and len(labels["path_lateral_5m"]) == len(state)
    assert not set(PATH_LABELS) & set(read_episode(dagger)["labels"]) and not derivable(read_episode(dagger)["meta"])
    assert not set(PATH_LABELS) & set(label_names(dagger))
    # decoding only other groups still derives them from the stored state
    assert set(PATH_LABELS) <= set(read_episode(expert, obs_groups=[])["labels"])
    assert not derivable({**meta, "state_layout": ["speed"]})
