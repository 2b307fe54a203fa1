"""Diverse training data: procedural train-split towns, random Navigate routes, cycled traffic
densities, per-town weather, the card's command and weather histograms."""
import json

import pytest

from drivesim.dataset import dataset_config
from drivesim.dataset.card import weather_kind
from scenes.presets import town_split
from drivesim.cli.dataset import load_config


def test_random_towns_are_of_the_train_split_and_densities_cycle():
    cfg = dataset_config({"towns": ["Town01"], "random_towns": 3, "random_towns_offset": 10,
                          "traffic_densities": [1.0, 4.0], "tasks": ["DriveSim-Navigate-v0"], "starts": ["random"]})
    assert cfg.all_towns() == ["Town01", "random:10", "random:11", "random:12"]
    assert {town_split(t) for t in cfg.all_towns()[1:]} == {"train"}
    assert [cfg.cell_kwargs(t)["traffic_density"] for t in cfg.all_towns()] == [1.0, 4.0, 1.0, 4.0]
    assert {k[1] for k in cfg.episode_keys()} == set(cfg.all_towns())


def test_densities_may_cycle_over_each_towns_episodes_so_one_town_holds_them_all(tmp_path, monkeypatch):
    import importlib

    import numpy as np

    from drivesim.dataset.card import dataset_summary

    collect_module = importlib.import_module("drivesim.dataset.collect")  # the package's `collect` is the function

    cfg = dataset_config({"towns": [], "random_towns": 2, "traffic_densities": [1.0, 2.0, 3.0, 4.0],
                          "density_cycle": "episodes", "seeds": [0, 1, 2, 3, 4], "tasks": ["DriveSim-Navigate-v0"],
                          "starts": ["random"]})
    first, second = cfg.all_towns()
    assert [cfg.density_of(first, s) for s in cfg.seeds] == [1.0, 2.0, 3.0, 4.0, 1.0]
    assert [cfg.density_of(second, s) for s in cfg.seeds] == [2.0, 3.0, 4.0, 1.0, 2.0]
    assert cfg.cell_kwargs(second, 3)["traffic_density"] == 1.0
    # a cell's episodes are driven in one env per density, each episode recording its own
    made = []

    class Env:
        def __init__(self, density):
            self.density = density

        def close(self):
            pass

    def episode(env, cfg, key, driver):
        made.append((key[3], env.density))
        return {"obs": {"state": np.zeros((2, 1), np.float32)}, "arrays": {"action": np.zeros((2, 2), np.float32)},
                "labels": {}, "meta": {"steps": 2, "collection_seconds": 1.0, "noisy_fraction": 0.0, "task": key[0],
                                       "town": key[1], "route_completion": 1.0, "collisions": 0,
                                       "state_layout": [], "traffic_density": cfg.density_of(key[1], key[3])}}

    monkeypatch.setattr("gymnasium.make", lambda *a, traffic_density=None, **kw: Env(traffic_density))
    monkeypatch.setattr(collect_module, "run_expert_episode", episode)
    (tmp_path / "episodes").mkdir()
    assert collect_module.collect_cell(str(tmp_path), collect_module.to_plain(cfg), "DriveSim-Navigate-v0", first, "random", list(cfg.seeds)) == 5
    assert made == [(0, 1.0), (4, 1.0), (1, 2.0), (2, 3.0), (3, 4.0)]
    assert dataset_summary(tmp_path)["traffic_densities"] == {"1.0": 2, "2.0": 1, "3.0": 1, "4.0": 1}


@pytest.mark.parametrize("data, message", [
    ({"towns": ["random:1000001"]}, r"towns\[0\]: random:1000001 is a test-split town"),
    ({"towns": ["random:2000004"]}, r"towns\[0\]: random:2000004 is a val-split town"),
    ({"starts": [5]}, r"starts\[0\]: must be 1-4 or random"),
    ({"towns": [], "random_towns": 0}, "towns: must not be empty"),
    ({"traffic_densities": [2.0], "env_kwargs": {"traffic_density": 1.0}}, "traffic_densities: set beside"),
    ({"traffic_densities": [2.0], "density_cycle": "seeds"}, "density_cycle: must be towns or episodes"),
])
def test_a_dataset_never_holds_a_held_out_town_and_bad_keys_are_named(data, message):
    with pytest.raises(ValueError, match=message):
        dataset_config(data)


def test_a_validation_dataset_draws_validation_split_towns_only():
    cfg = dataset_config({"purpose": "validation", "towns": ["random:2000900"], "random_towns": 2,
                          "random_towns_offset": 1000})
    assert cfg.all_towns() == ["random:2000900", "random:2001000", "random:2001001"]
    for town, kind in (("random:5", "train-split"), ("Town01", "preset"), ("random:1000001", "test-split")):
        with pytest.raises(ValueError, match=rf"towns\[0\]: {town} is a {kind} town: a validation dataset holds"):
            dataset_config({"purpose": "validation", "towns": [town]})
    with pytest.raises(ValueError, match="purpose: must be one of train, validation, got 'test'"):
        dataset_config({"purpose": "test"})
    with pytest.raises(ValueError, match="offset 999999 \\+ count 2 exceeds"):
        dataset_config({"purpose": "validation", "towns": [], "random_towns": 2, "random_towns_offset": 999_999})


def test_the_shipped_diverse_config_loads_by_name_and_covers_the_split():
    cfg = load_config(["navigate_diverse", "random_towns=5"])
    assert cfg.tasks == ("DriveSim-Navigate-v0",) and cfg.starts == ("random",)
    assert len(cfg.all_towns()) == 5 and all(town_split(t) == "train" for t in cfg.all_towns())
    with pytest.raises(ValueError, match="no such config file or shipped config .*navigate_diverse"):
        load_config(["navigate_diverse_typo"])


def test_weather_kinds_for_the_card():
    assert weather_kind(None) == "fixed daylight" and weather_kind("unrecorded") == "unrecorded"
    assert weather_kind({"time_of_day_h": 22.0, "fog_visibility_m": 50.0, "rain": 0.0}) == "night+fog"
    assert weather_kind({"time_of_day_h": 12.0, "fog_visibility_m": 0.0, "rain": 0.0}) == "clear day"


@pytest.mark.slow
def test_a_diverse_collection_draws_each_town_its_own_weather_and_counts_commands(tmp_path):
    """Two random towns, seed 0 each: two routes, two weathers (the weather is drawn from the
    seed and the town), and the card's command histogram adds up to the frames."""
    from drivesim.dataset import collect

    cfg = load_config(["navigate_diverse", "random_towns=2", "seeds=[0]", "max_episode_steps=150",
                       "sensors.rgb.enabled=false", "sensors.depth.enabled=false", "sensors.lidar.enabled=false"])
    card = collect(tmp_path, cfg, workers=1, show_progress=False)
    from drivesim.dataset.shards import list_episodes, read_meta

    metas = [read_meta(p) for p in list_episodes(tmp_path)]
    assert len(metas) == 2 and metas[0]["weather"] != metas[1]["weather"]
    assert sum(card["commands"].values()) == card["frames"] == sum(m["steps"] for m in metas)
    assert metas[0]["state_layout"][3:5] == ["target_x", "target_y"]
    assert json.loads((tmp_path / "card.json").read_text())["weathers"]
    assert "frames per command" in (tmp_path / "card.md").read_text()
