"""Benchmark suites: the shipped files, their checks, the leaderboard figures and a resumable run."""
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from drivesim.evaluation.places import PLACES
from drivesim.evaluation.suite import load_suite, verify_routes
from drivesim.evaluation.suite_report import infraction_penalty, totals
from drivesim.evaluation.suite_run import jobs_left, read_episodes, run_suite, start_run
from drivesim.world.weather import WeatherConfig, WeatherState, draw_state, randomize_can_draw
from scenes.presets import PRESETS, town_split
from tests.drivesim.helpers import random_spec, tiny_suite, write_suite

ROOT = Path(__file__).resolve().parents[2]


def test_the_shipped_suites_hold_what_they_promise_and_match_the_code():
    test, dev = load_suite("test"), load_suite("dev")
    for suite in (test, dev):
        verify_routes(suite)  # every route is the one this code draws
        assert len({r.id for r in suite.routes}) == len(suite.routes)
        assert len(suite.traffic_seeds) >= 3
    towns = {r.town for r in test.routes}
    assert set(PRESETS) <= towns
    assert len({t for t in towns if town_split(t) == "test"}) >= 20
    assert towns <= set(PRESETS) | {t for t in towns if town_split(t) == "test"}
    assert {town_split(r.town) for r in dev.routes} == {"val"}
    assert not {r.town for r in dev.routes} & towns  # choosing models never reads a test town
    assert len(test.held_out_weathers) >= 2
    used = {r.weather for r in test.routes}
    assert set(test.held_out_weathers) <= used
    held_out = {tuple(test.weathers[w].values()) for w in test.held_out_weathers}
    assert not {tuple(w.values()) for w in dev.weathers.values()} & held_out


def test_held_out_weathers_are_outside_what_training_randomization_draws():
    """Training data draws its weather with ``randomize``: 20,000 draws are all 'drawable', and
    none comes near a held-out weather of the test suite (night, dense fog)."""
    test = load_suite("test")
    rng = np.random.default_rng(0)
    cfg = WeatherConfig(enabled=True, randomize=True)
    draws = [draw_state(cfg, rng) for _ in range(20_000)]
    assert all(randomize_can_draw(s) for s in draws)
    assert min(s.daylight for s in draws) > 0.25  # the sun always up: no draw renders a night
    fogs = np.array([s.fog_visibility_m for s in draws])
    for name in test.held_out_weathers:
        w = test.weathers[name]
        night = WeatherState.from_dict(w).daylight == 0.0  # as dark as any hour of the night
        dense = 0 < w["fog_visibility_m"] < 30.0
        assert night or dense, name
        if dense:
            assert fogs[np.isfinite(fogs)].min() > w["fog_visibility_m"] + 5.0


@pytest.mark.parametrize("change, message", [
    (lambda d: d.update(colour="red"), "suite.yaml: colour: unknown key"),
    (lambda d: d["routes"][0].update(town="random:5"), r"routes\[0\].town: 'random:5' is not a town a test suite"),
    (lambda d: d["routes"][1].update(id="tiny-0"), r"routes\[1\].id: must be a unique"),
    (lambda d: d["routes"][0].update(weather="snow"), r"routes\[0\].weather: unknown weather"),
    (lambda d: d["weathers"].update(night={"time_of_day_h": 16.0}), "held_out_weathers.night: is a weather that"),
    (lambda d: d["weathers"]["wet_dusk"].update(time_of_day_h=19.0), "weathers.wet_dusk: is not held out, but"),
    (lambda d: d.update(purpose="train"), "purpose: must be one of test, dev"),
])
def test_a_bad_suite_file_is_refused_naming_the_key(tmp_path, change, message):
    data = tiny_suite()
    change(data)
    with pytest.raises(ValueError, match=message):
        load_suite(str(write_suite(tmp_path, data)))


def test_a_route_the_code_no_longer_draws_is_refused(tmp_path):
    data = tiny_suite()
    data["routes"][1]["length_m"] += 3.0
    with pytest.raises(ValueError, match="route tiny-1 is .* by this code: .* needs a new version"):
        verify_routes(load_suite(str(write_suite(tmp_path, data))))


def test_leaderboard_figures_from_episode_records():
    base = {"collisions_pedestrian": 0, "collisions_vehicle": 0, "collisions_static": 0, "red_lights": 0,
            "held_out_weather": False}
    records = [{**base, "route_completion": 1.0, "driving_score": 0.7, "red_lights": 1, "route_length_m": 500.0,
                "ended_by": "success"},
               {**base, "route_completion": 0.5, "driving_score": 0.3, "collisions_vehicle": 1,
                "route_length_m": 400.0, "ended_by": "collision"},
               {**base, "route_completion": 0.0, "driving_score": 0.0, "route_length_m": 300.0, "ended_by": "off_road"}]
    t = totals(records)
    assert t["km_driven"] == pytest.approx(0.7)
    assert t["route_completion"] == pytest.approx(0.5) and t["driving_score"] == pytest.approx(1.0 / 3)
    assert t["infraction_penalty"] == pytest.approx((0.7 + 0.6 + 1.0) / 3)
    assert t["per_km"]["red_light"] == pytest.approx(1 / 0.7)
    assert t["per_km"]["collisions_vehicle"] == pytest.approx(1 / 0.7)
    assert t["per_km"]["off_road"] == pytest.approx(1 / 0.7) and t["per_km"]["agent_blocked"] == 0.0
    assert t["endings"] == {"success": 1, "collision": 1, "off_road": 1}
    assert infraction_penalty({**base, "collisions_pedestrian": 1, "collisions_static": 2}) == \
        pytest.approx(0.5 * 0.65 ** 2)
    assert totals([{**records[2]}])["per_km"]["off_road"] is None  # no distance driven: no rate
    assert t["failures_at"] == {"unknown": {"collision": 1, "off_road": 1}}  # records from before ended_at
    placed = [{**records[0], "ended_at": "junction"}, {**records[1], "ended_at": "bend"},
              {**records[2], "ended_at": "bend"}, {**records[2], "ended_at": "lane", "ended_by": "blocked"}]
    assert totals(placed)["failures_at"] == {"bend": {"collision": 1, "off_road": 1}, "lane": {"blocked": 1}}


def test_a_run_records_each_episode_and_resumes_without_redriving(tmp_path):
    suite = load_suite(str(write_suite(tmp_path, tiny_suite())))
    out = tmp_path / "run"
    start_run(out, suite, {"random": {"source": "random", "sha256": None}})
    assert run_suite(suite, {"random": "random"}, out, random_spec) == 4
    first = sorted(read_episodes(out), key=lambda r: (r["route_id"], r["traffic_seed"]))
    assert [(r["route_id"], r["traffic_seed"]) for r in first] == [("tiny-0", 0), ("tiny-0", 1), ("tiny-1", 0),
                                                                   ("tiny-1", 1)]
    assert [r["held_out_weather"] for r in first] == [False, False, True, True]
    assert all(r["ended_at"] in PLACES for r in first)
    # a kill tore the last line of one file and lost the line before it: only that episode is driven again
    part = out / "episodes" / "random" / "tiny-1.jsonl"
    lines = part.read_text().splitlines()
    part.write_text(lines[0] + "\n" + lines[1][: len(lines[1]) // 2])
    assert jobs_left(out, suite, ["random"]) == [("random", "tiny-1", [1])]
    assert run_suite(suite, {"random": "random"}, out, random_spec) == 1
    again = sorted(read_episodes(out), key=lambda r: (r["route_id"], r["traffic_seed"]))
    assert again == first  # the same episode, driven again from the same seeds
    assert run_suite(suite, {"random": "random"}, out, random_spec) == 0


def test_resuming_into_another_suite_version_or_policy_is_refused(tmp_path):
    suite = load_suite(str(write_suite(tmp_path, tiny_suite())))
    out = tmp_path / "run"
    start_run(out, suite, {"bc": {"source": "a.pt", "sha256": "1"}})
    with pytest.raises(ValueError, match="policy 'bc' was a.pt there, now b.pt"):
        start_run(out, suite, {"bc": {"source": "b.pt", "sha256": "2"}})
    newer = load_suite(str(write_suite(tmp_path, tiny_suite(version=3))))
    with pytest.raises(ValueError, match="holds a run of suite test@2, not test@3"):
        start_run(out, newer, {"bc": {"source": "a.pt", "sha256": "1"}})


def test_the_cli_refuses_grid_flags_and_unknown_suites(capsys):
    from drivesim.cli import eval as eval_cli

    assert eval_cli.main(["--suite", "test", "--towns", "Town01"]) == 2
    assert "--towns: a suite fixes its routes" in capsys.readouterr().err
    assert eval_cli.main(["--suite", "nowhere"]) == 2
    assert "--suite: no suite 'nowhere' (shipped: dev, test" in capsys.readouterr().err
    assert eval_cli.main(["--suite", "dev", "--routes", "dev-999"]) == 2
    assert "--routes: 'dev-999' is not a route of suite dev@2" in capsys.readouterr().err


@pytest.mark.slow
def test_a_killed_suite_evaluation_continues_where_it_stopped(tmp_path):
    """drivesim-eval --suite killed (SIGKILL) after its first episodes: run again, it drives only
    the rest, and every episode is recorded once."""
    suite_file = write_suite(tmp_path, tiny_suite(traffic_seeds=[0, 1, 2]))
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "drivesim.cli.eval", "--suite", str(suite_file), "--policy", "random", "--out", str(out),
           "--no-progress"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    deadline = time.time() + 300
    while time.time() < deadline and len(read_episodes(out)) < 2 and proc.poll() is None:
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    before = read_episodes(out)
    assert 2 <= len(before) < 6
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    after = read_episodes(out)
    assert len(after) == 6 and len({(r["route_id"], r["traffic_seed"]) for r in after}) == 6
    assert all(r in after for r in before)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["policies"]["random"]["complete"] and summary["suite"] == "test@2"
    assert math.isclose(summary["policies"]["random"]["total"]["route_completion"],
                        sum(r["route_completion"] for r in after) / 6)
    cells = pd.read_csv(out / "eval.csv")  # the cell table: a route per cell, its traffic seeds its episodes
    assert sorted(cells["start"]) == sorted({r["route_id"] for r in after}) and set(cells["episodes"]) == {3}
    for _, cell in cells.iterrows():
        mine = [r["route_completion"] for r in after if r["route_id"] == cell["start"]]
        assert cell["policy"] == "random" and math.isclose(cell["route_completion"], sum(mine) / 3)


def test_shipped_training_data_never_holds_a_suite_town_or_held_out_weather():
    """Every shipped dataset config: its towns are none of the test or dev suites', and its
    weather (fixed, or drawn by randomize) is none of the held-out ones."""
    from drivesim.dataset.collect import dataset_config
    from drivesim.world.weather import WeatherState
    from drivesim.cli.dataset import SHIPPED

    test, dev = load_suite("test"), load_suite("dev")
    suite_towns = {r.town for s in (test, dev) for r in s.routes}
    configs = sorted(SHIPPED.glob("*.yaml"))
    assert configs
    for path in configs:
        cfg = dataset_config(yaml.safe_load(path.read_text()))
        assert not set(cfg.all_towns()) & suite_towns, path.name
        weather = WeatherConfig(**{"enabled": True, **((cfg.env_kwargs.get("world") or {}).get("weather") or {})})
        navigate = cfg.tasks == ("DriveSim-Navigate-v0",)
        for name in test.held_out_weathers:
            w = test.weathers[name]
            state = WeatherState(w["time_of_day_h"], w["fog_visibility_m"] or math.inf, w["rain"])
            if weather.randomize or navigate:
                assert not randomize_can_draw(state), (path.name, name)
            else:
                assert (weather.time_of_day_h, weather.fog_visibility_m, weather.rain) != tuple(w.values())
