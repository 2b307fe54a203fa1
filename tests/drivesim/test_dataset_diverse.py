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


@pytest.mark.parametrize("data, message", [
    ({"towns": ["random:1000001"]}, r"towns\[0\]: random:1000001 is a test-split town"),
    ({"towns": ["random:2000004"]}, r"towns\[0\]: random:2000004 is a val-split town"),
    ({"starts": [5]}, r"starts\[0\]: must be 1-4 or random"),
    ({"towns": [], "random_towns": 0}, "towns: must not be empty"),
    ({"traffic_densities": [2.0], "env_kwargs": {"traffic_density": 1.0}}, "traffic_densities: set beside"),
])
def test_a_dataset_never_holds_a_held_out_town_and_bad_keys_are_named(data, message):
    with pytest.raises(ValueError, match=message):
        dataset_config(data)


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
