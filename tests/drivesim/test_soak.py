"""The soak tools: gridlock detection, and short env / traffic soaks with their figures."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from drivesim.roads.lane_tensors import LaneTensors
from drivesim.world.traffic import Traffic, TrafficConfig
from drivesim.world.traffic_watch import GridlockWatch
from scenes import load_town
from drivesim.cli import soak


def test_a_car_standing_past_the_limit_is_one_gridlock_until_it_moves():
    town = load_town("Town02")
    tr = Traffic(LaneTensors(town.lanes), 1, TrafficConfig(density=4, max_vehicles=8))
    tr.reset(torch.arange(1), np.random.default_rng(0), np.array([town.start(1).position]), seed=0)
    watch = GridlockWatch(tr, dt=0.5, limit_s=10.0)
    tr.v[0, 0] = 0.0
    tr.v[0, 1:] = 5.0
    for _ in range(25):  # 12.5 s standing
        assert watch.update() == (1 if _ == 20 else 0)
    assert watch.events == 1 and watch.longest_stop_s == 12.5
    tr.v[0, 0] = 3.0  # it moves, then stands again past the limit: a second event
    watch.update()
    tr.v[0, 0] = 0.0
    for _ in range(22):
        watch.update()
    assert watch.events == 2


def test_traffic_soak_reports_every_town():
    out = soak.soak_traffic(["Town01", "Town02"], density=6.0, seconds=20.0, max_vehicles=24)
    assert set(out) == {"Town01", "Town02"}
    for r in out.values():
        assert r["vehicles"] > 0 and r["gridlocks"] == 0 and r["longest_stop_s"] < 20.0 and r["mean_speed_mps"] > 1.0


@pytest.mark.slow
def test_env_soak_holds_memory_and_descriptors():
    sensors = {"rgb": {"width": 32, "height": 32}, "depth": {"width": 32, "height": 32},
               "lidar": {"num_points": 128, "channels": 8, "horizontal_resolution_deg": 4.0, "ring_width": 32,
                         "ring_height": 8}}
    r = soak.soak_env(200, 4, ["Town01", "Town02"], max_episode_steps=80, sensors=sensors)
    assert r["resets"] >= 2 and r["rebuilds"] == 4
    assert r["fds"]["after_rebuilds"] <= r["fds"]["start"] + 2  # no descriptor left open per env
    assert r["rss_growth_steps_mb"] < 20  # stepping does not leak
    assert r["rss_growth_rebuilds_mb"] < 150  # a rebuild frees its scene (the two towns stay cached)
    assert r["step_time_late"]["p99_ms"] > 0 and r["step_time_early"]["p50_ms"] > 0


def test_dense_traffic_has_no_npc_collisions_where_connectors_share_a_start():
    """Town01 at 12 NPCs per km: a car going straight on used to run into the car ahead turning
    off the same lane (two connectors, one start), 20 s in; the shared stretch now counts."""
    out = soak.soak_traffic(["Town01"], density=12.0, seconds=40.0, max_vehicles=48)["Town01"]
    assert out["vehicles"] == 47 and out["collision_steps"] == 0 and out["gridlocks"] == 0


def test_connectors_leaving_one_lane_share_their_first_metres():
    town = load_town("Town01")
    lt = LaneTensors(town.lanes)
    straight, turn = 116, 118  # both leave lane 14
    assert int(lt.pred[straight]) == int(lt.pred[turn]) == 14
    assert 1.0 < float(lt.shared_start[straight, turn]) < 10.0
    assert float(lt.shared_start[straight, straight]) == 0.0 and float(lt.shared_start[straight, 14]) == 0.0
