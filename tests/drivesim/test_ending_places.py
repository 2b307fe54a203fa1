"""Where an episode ended: at a junction, on a bend or on a lane, from the route around the ego."""
from types import SimpleNamespace

import numpy as np
import pytest
import torch

from drivesim.evaluation.places import ending_place
from drivesim.roads.route_tracker import RouteTracker
from scenes.presets import load_town


def _env(route, s: float):
    tracker = RouteTracker(1, "cpu", waypoint_spacing=2.0)
    tracker.set_routes(torch.tensor([0]), [route])
    tracker.s[:] = s
    return SimpleNamespace(unwrapped=SimpleNamespace(route=tracker))


def _bend_route(radius: float = 15.0) -> np.ndarray:
    """100 m east, a left quarter circle of ``radius``, 100 m north: no junction on it."""
    east = np.stack([np.linspace(0, 100, 101), np.zeros(101)], 1)
    a = np.linspace(-np.pi / 2, 0, 25)
    arc = np.stack([100 + radius * np.cos(a), radius + radius * np.sin(a)], 1)
    north = np.stack([np.full(100, 100.0 + radius), np.linspace(radius + 1, radius + 100, 100)], 1)
    return np.concatenate([east, arc[1:], north])


@pytest.mark.parametrize("s, place", [
    (40.0, "lane"),   # 60 m before the bend
    (90.0, "bend"),   # 10 m before it: the bend is within the 20 m ahead
    (112.0, "bend"),  # inside it
    (128.0, "bend"),  # 4 m past its end, off the road on its far side: still that bend
    (200.0, "lane")])
def test_a_bend_is_a_sharp_turn_of_the_route_around_the_ego_and_not_a_junction(s, place):
    assert ending_place(_env(_bend_route(), s)) == place


def test_a_gentle_curve_and_a_small_kink_are_lanes():
    assert ending_place(_env(_bend_route(radius=60.0), 130.0)) == "lane"  # inside a 60 m curve
    kink = np.array([[0.0, 0.0], [100.0, 0.0], [200.0, 100.0 * np.tan(np.radians(8.0))]])
    assert ending_place(_env(kink, 100.0)) == "lane"  # 8 degrees at one vertex


def test_near_a_turn_at_a_junction_is_the_junction():
    route = load_town("Town01").starts[3].route
    junctions = [(s_in, s_out) for s_in, s_out, turn in route.junctions() if turn != "follow"]
    assert junctions, "Town01 start 4's route turns at a junction"
    s_in, s_out = junctions[0]
    assert ending_place(_env(route, s_in - 5.0)) == "junction"
    assert ending_place(_env(route, (s_in + s_out) / 2)) == "junction"
    assert ending_place(_env(route, s_in - 30.0)) != "junction"  # still 30 m away


def test_an_env_without_a_route_has_no_place():
    assert ending_place(SimpleNamespace(unwrapped=SimpleNamespace())) == ""
