"""A policy's training exposure (towns, weathers) is recorded in its BC file and read by a suite,
which refuses to report seen routes as held out."""
import numpy as np
import pytest
import torch

from drivesim.dataset import write_episode
from drivesim.evaluation.suite import load_suite
from policies.exposure import episodes_exposure, seen_by, training_exposure
from tests.policies.helpers import COMMAND_LAYOUT, synthetic_episode as _episode
from tests.rl.helpers import TINY_FUSION
from drivesim.cli.eval_suite import describe, not_held_out

NIGHT = {"time_of_day_h": 23.0, "fog_visibility_m": 0.0, "rain": 0.0}


def _shards(root, towns_weathers):
    """Command-mode episodes of ``(town, weather)``, with the dataset.yaml that names their sensors."""
    import yaml

    (root / "episodes").mkdir(parents=True)
    rng = np.random.default_rng(0)
    paths = []
    sensors = {"rgb": {"width": 32, "height": 32}, "depth": {"width": 32, "height": 32},
               "lidar": {"num_points": 128}, "state": {"route": "command"}}
    (root / "dataset.yaml").write_text(yaml.safe_dump({"sensors": sensors}))
    for i, (town, weather) in enumerate(towns_weathers):
        ep = _episode(rng, 24)
        ep["obs"]["state"] = np.tile(np.arange(8, dtype=np.float32), (24, 1))
        meta = {"task": "DriveSim-LaneKeep-v0", "town": town, "start": 1, "seed": i, "steps": 24,
                "state_layout": COMMAND_LAYOUT, "weather": weather}
        paths.append(write_episode(root / "episodes" / f"ep{i}.h5", ep["obs"], ep["arrays"], ep["labels"], meta))
    return paths


def test_exposure_of_episodes_names_their_towns_and_weathers(tmp_path):
    paths = _shards(tmp_path, [("Town01", None), ("random:7", NIGHT), ("random:7", NIGHT)])
    exposure = episodes_exposure(paths[:2], paths[2:])
    assert exposure["towns"] == ["Town01", "random:7"] and exposure["selection_towns"] == ["random:7"]
    assert set(exposure["weathers"]) == {"daylight", (23.0, 0.0, 0.0)}


def test_a_suite_flags_the_routes_a_policy_saw():
    suite = load_suite("test")
    town01 = [r.id for r in suite.routes if r.town == "Town01"]
    night = [r.id for r in suite.routes if r.weather == "night"]
    trained = {"towns": ["Town01"], "weathers": ["daylight", "randomized", (23.2, 0.0, 0.0)], "selection_towns": []}
    seen = not_held_out(suite, trained)
    assert {rid for rid, why in seen.items() if "town" in why} == set(town01)
    assert {rid for rid, why in seen.items() if "weather" in why} == set(night)  # randomized never draws night
    assert "trained or selected on the towns of 2 routes" in describe(seen)
    assert not not_held_out(suite, {"towns": ["random:5"], "weathers": ["randomized"], "selection_towns": []})
    # an evening with the sun down is the same dark as the suite's 23 h night: seen
    dusk = {"towns": [], "weathers": [(20.0, 0.0, 0.0)], "selection_towns": []}
    assert {rid for rid, why in not_held_out(suite, dusk).items() if "weather" in why} >= set(night)
    assert seen_by(None, "Town02", NIGHT) == ["unknown"]
    assert set(not_held_out(suite, None)) == {r.id for r in suite.routes}


def test_a_bc_file_records_its_exposure_and_the_test_suite_refuses_it(tmp_path, capsys):
    from drivesim.cli import eval as eval_cli
    from drivesim.cli.pretrain_driving import main as pretrain

    _shards(tmp_path / "data", [("Town01", None), ("Town01", None), ("random:3", None)])
    out = tmp_path / "bc"
    torch.manual_seed(0)
    assert pretrain(["--data", str(tmp_path / "data"), "--out", str(out), "max_updates=2", "val_fraction=0",
                     f"policy.fusion_overrides={TINY_FUSION}".replace("'", '"'), "policy.latent_dim=16"]) == 0
    exposure = training_exposure(str(out / "bc.pt"))
    assert exposure["towns"] == ["Town01", "random:3"] and exposure["weathers"] == ["daylight"]
    capsys.readouterr()
    assert eval_cli.main(["--suite", "test", "--policy", str(out / "bc.pt"), "--out", str(tmp_path / "s")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "trained or selected on the towns of 2 routes (test-000, test-001)" in err
    assert "--allow-seen" in err and not (tmp_path / "s").exists()


def test_a_bc_file_without_a_record_is_not_called_held_out(tmp_path):
    payload = {"format": "drivesim-bc/1", "policy_config": {}, "obs_spec": {}, "num_actions": 2, "state_dict": {}}
    torch.save(payload, tmp_path / "bc.pt")
    assert training_exposure(str(tmp_path / "bc.pt")) is None
    assert "not recorded" in describe(not_held_out(load_suite("test"), None))


@pytest.mark.parametrize("env_cfg, expected", [
    ({"env_id": "DriveSim-LaneKeep-v0", "town": "Town02"}, "daylight"),
    ({"env_id": "DriveSim-Navigate-v0", "town": "random:4"}, "randomized"),
    ({"env_id": "DriveSim-Navigate-v0", "world": {"weather": {"time_of_day_h": 23.0}}}, (23.0, 0.0, 0.0)),
])
def test_a_checkpoint_adds_its_training_env(tmp_path, env_cfg, expected):
    from policies.exposure import _env_weather

    assert _env_weather(env_cfg) == expected


def test_a_checkpoint_trained_on_a_town_pool_saw_every_town_of_it(tmp_path):
    path = tmp_path / "model_00000010.pt"
    torch.save({"env_cfg": {"env_id": "DriveSim-Navigate-v0", "town": ["random:4", "random:5"]}, "config": {}}, path)
    exposure = training_exposure(str(path))
    assert exposure["towns"] == ["random:4", "random:5"] and exposure["weathers"] == ["randomized"]
    assert seen_by(exposure, "random:5", NIGHT) == ["town"]
