"""Kinematic bicycle model: straight line, turning radius, and limits."""
import math

import torch

from drivesim.world.vehicle import ACCEL, SPEED, STEER, VehicleConfig, VehicleModel


def make(num_envs=1, **kw):
    model = VehicleModel(VehicleConfig.from_dict(kw), num_envs)
    model.reset(torch.arange(num_envs), torch.zeros(num_envs, 2), torch.zeros(num_envs))
    return model


def run(model, action, steps):
    a = torch.tensor(action, dtype=torch.float32).expand(model.state.shape[0], 2)
    for _ in range(steps):
        model.step(a)
    return model.state


def test_straight_line_constant_acceleration():
    m = make(max_accel=2.0, max_speed=30.0)
    s = run(m, [0.0, 1.0], 40)  # 2 s at 2 m/s^2
    assert abs(float(s[0, SPEED]) - 4.0) < 1e-4
    assert abs(float(s[0, 0]) - 0.5 * 2.0 * 2.0 ** 2) < 1e-3  # x = a t^2 / 2, exact
    assert abs(float(s[0, 1])) < 1e-6 and abs(float(s[0, 2])) < 1e-6
    assert abs(float(s[0, ACCEL]) - 2.0) < 1e-4


def test_turning_radius_is_wheelbase_over_tan_steer():
    m = make(wheelbase=2.7, max_steer=math.radians(30), max_steer_rate=100.0)
    m.state[:, SPEED] = 5.0
    centre = torch.tensor([0.0, 2.7 / math.tan(math.radians(30))])
    radii = []
    for _ in range(200):
        m.step(torch.tensor([[1.0, 0.0]]))
        radii.append(float((m.state[0, :2] - centre).norm()))
    # the first step turns the wheels (rate limit high, so instantly); afterwards on the circle
    expected = 2.7 / math.tan(math.radians(30))
    assert max(abs(r - expected) for r in radii[1:]) < 1e-3
    assert abs(float(m.state[0, STEER]) - math.radians(30)) < 1e-6


def test_limits_steer_rate_speed_clamp_and_braking():
    m = make(max_steer=math.radians(30), max_steer_rate=math.radians(60), max_speed=10.0,
             max_accel=4.0, max_brake=8.0)
    m.step(torch.tensor([[1.0, 0.0]]))
    assert abs(float(m.state[0, STEER]) - math.radians(60) * 0.05) < 1e-6  # rate-limited
    run(m, [-1.0, 1.0], 200)
    assert abs(float(m.state[0, STEER]) + math.radians(30)) < 1e-6  # saturates at -max_steer
    assert abs(float(m.state[0, SPEED]) - 10.0) < 1e-5  # speed clamp
    m.step(torch.tensor([[0.0, -1.0]]))
    assert abs(float(m.state[0, SPEED]) - (10.0 - 8.0 * 0.05)) < 1e-5  # braking limit
    run(m, [0.0, -1.0], 100)
    assert float(m.state[0, SPEED]) == 0.0  # no reverse


def test_batch_rows_are_independent():
    m = make(num_envs=3)
    a = torch.tensor([[0.0, 1.0], [0.5, 0.5], [0.0, -1.0]])
    for _ in range(20):
        m.step(a)
    single = make()
    for _ in range(20):
        single.step(a[1:2])
    assert torch.allclose(m.state[1], single.state[0])
    assert float(m.state[2, SPEED]) == 0.0 and float(m.state[0, SPEED]) > 0


def test_least_braking_is_the_same_action_as_the_pedal_it_replaces():
    """Braking past a stop does nothing more (speed clamps at 0): the cut-back pedal gives the same
    next state, a stopped car's full brake becomes 0, and throttle or a brake that does not stop
    the car within the step is kept."""
    from drivesim.world.vehicle import least_braking

    cfg = VehicleConfig()
    gen = torch.Generator().manual_seed(0)
    speed = torch.cat([torch.zeros(4), torch.rand(60, generator=gen) * 0.8, torch.rand(36, generator=gen) * 15])
    pedal = torch.rand(100, generator=gen) * 2 - 1
    pedal[:4] = torch.tensor([-1.0, -0.3, 0.0, 0.5])
    least = least_braking(pedal, speed, cfg)
    states = []
    for p in (pedal, least):
        m = make(num_envs=100)
        m.state[:, SPEED] = speed
        states.append(m.step(torch.stack([torch.zeros(100), p], -1)).clone())
    assert torch.allclose(states[0], states[1], atol=1e-5)
    assert least[:4].tolist() == [0.0, 0.0, 0.0, 0.5]
    assert bool((least >= pedal).all()) and bool((least.abs() <= pedal.abs()).all())
    kept = (pedal >= 0) | (speed > -pedal * cfg.max_brake * cfg.dt)
    assert torch.equal(least[kept], pedal[kept]) and bool((~kept[4:]).any())
