"""DAgger's mixing rules: per-step beta, and the expert's takeover when the driver strays or stalls."""
import numpy as np
import pytest

from drivesim.dataset import dataset_config
from drivesim.dataset.card import _takeovers
from drivesim.dataset.mixing import DriverMixer, TakeoverConfig


def labels(lateral: float = 0.0, heading: float = 0.0, speed: float = 5.0,
           target: float = 8.0) -> dict[str, np.ndarray]:
    return {"lateral_error": np.float32(lateral), "heading_error": np.float32(heading), "speed": np.float32(speed),
            "target_speed": np.float32(target)}


def mixer(mixing: str = "takeover", beta: float = 0.0, seed: int = 0, **takeover) -> DriverMixer:
    return DriverMixer(mixing, beta, TakeoverConfig(**takeover), np.random.default_rng(seed))


def test_step_mixing_draws_beta_per_step_as_dagger_always_did():
    """``step`` is the old rule bit for bit: one draw per step from the episode's generator."""
    m, reference = mixer("step", beta=0.3, seed=7), np.random.default_rng(7)
    chosen = [m.expert_drives(labels(lateral=5.0, target=10.0)) for _ in range(500)]  # deviations do not matter here
    assert chosen == [bool(reference.random() < 0.3) for _ in range(500)]
    assert 0.2 < np.mean(chosen) < 0.4 and m.summary()["takeovers"] == 0


def test_a_lateral_excursion_hands_the_car_to_the_expert_for_hold_steps():
    m = mixer(lateral_m=1.0, hold_steps=5)
    drives = [m.expert_drives(labels(lateral=x)) for x in (0.2, 0.9, -1.2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)]
    assert drives == [False, False, True, True, True, True, True, False, False]
    assert m.summary() == {"takeovers": 1, "takeovers_lateral": 1, "takeovers_heading": 0, "takeovers_overspeed": 0,
                           "takeovers_stall": 0}


def test_the_expert_takes_over_again_when_the_car_is_still_off_at_the_end_of_a_hold():
    m = mixer(lateral_m=1.0, hold_steps=3)
    drives = [m.expert_drives(labels(lateral=2.0)) for _ in range(7)]
    assert all(drives) and m.summary()["takeovers"] == 3  # at steps 0, 3 and 6


def test_a_heading_error_calls_the_expert_in_and_beta_applies_outside_takeovers():
    m = mixer(beta=1.0, heading_rad=0.3, hold_steps=2)
    assert all(m.expert_drives(labels(heading=h)) for h in (0.0, -0.5, 0.0, 0.0))
    assert m.summary()["takeovers_heading"] == 1


def test_driving_well_above_the_experts_target_speed_calls_the_expert_in():
    """The target speed brakes comfortably for a red light or a leader: 3 m/s above it, the
    driver is late to brake."""
    m = mixer(overspeed=3.0, hold_steps=1)
    assert [m.expert_drives(labels(speed=8.0, target=t)) for t in (8.0, 5.5, 4.9, 0.0)] == [False, False, True, True]
    assert m.summary()["takeovers_overspeed"] == 2


def test_standing_where_the_expert_would_drive_is_a_stall_but_a_stop_the_expert_makes_is_not():
    m = mixer(stall_steps=4, hold_steps=2)
    at_red = [m.expert_drives(labels(speed=0.0, target=0.0)) for _ in range(20)]  # the expert's target speed is 0
    assert not any(at_red)
    stalled = [m.expert_drives(labels(speed=0.0, target=6.0)) for _ in range(6)]
    assert stalled == [False, False, False, True, True, False]  # the count starts again after the takeover
    assert m.summary()["takeovers_stall"] == 1


def test_mixing_settings_are_checked_by_name():
    cfg = dataset_config({"driver": {"policy": "x.pt", "mixing": "takeover", "takeover": {"lateral_m": 0.5}}})
    assert cfg.driver.takeover.lateral_m == 0.5 and cfg.driver.takeover.hold_steps == 20
    with pytest.raises(ValueError, match=r"driver\.mixing: must be one of step, takeover"):
        dataset_config({"driver": {"policy": "x.pt", "mixing": "episode"}})
    with pytest.raises(ValueError, match=r"driver\.takeover\.hold_steps"):
        dataset_config({"driver": {"mixing": "takeover", "takeover": {"hold_steps": 0}}})
    with pytest.raises(ValueError, match=r"driver\.takeover\.lateral_m"):
        dataset_config({"driver": {"takeover": {"lateral_m": -1.0}}})
    with pytest.raises(ValueError, match=r"driver\.takeover\.lateral"):
        dataset_config({"driver": {"takeover": {"lateral": 1.0}}})


def test_the_card_counts_takeovers_per_km_driven_and_by_cause():
    meta = {"mixing": "takeover", "route_length_m": 500.0, "route_completion": 0.4, "takeovers": 3,
            "takeovers_lateral": 2, "takeovers_heading": 0, "takeovers_overspeed": 0, "takeovers_stall": 1}
    summary = _takeovers([meta, {**meta, "takeovers": 1, "takeovers_lateral": 1, "takeovers_stall": 0},
                          {"mixing": "step", "route_length_m": 900.0, "route_completion": 1.0}])
    assert summary == {"total": 4, "per_km": pytest.approx(10.0), "lateral": 3, "heading": 0, "overspeed": 0,
                       "stall": 1}
    assert _takeovers([{"route_length_m": 900.0, "route_completion": 1.0}]) is None
