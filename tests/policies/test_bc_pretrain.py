"""Behaviour cloning of the whole fusion model on an expert dataset: the loss falls on a tiny
dataset, the BC file loads into SAC by parameter name, a foreign file is refused without running
its code, and the BC model drives as an evaluation policy."""
import csv
import os

import numpy as np
import pytest
import torch

from drivesim.dataset import write_episode
from policies.pretrain.driving import DrivingDataset, select_episodes, split_episodes
from policies.pretrain.driving_model import AUX_LABELS, load_bc_model
from policies.pretrain.driving_train import BCConfig, evaluate, train_bc
from policies.rl.bc_file import BCFileError, read_bc_file
from policies.rl.config import PolicyConfig, train_config
from policies.rl.networks import SACActorCritic
from tests.policies.helpers import COMMAND_LAYOUT, TINY_BC_POLICY as POLICY, synthetic_episode as _episode
from tests.rl.helpers import TINY_FUSION





@pytest.fixture(scope="module")
def synthetic_dataset(tmp_path_factory):
    root = tmp_path_factory.mktemp("bc_data")
    (root / "episodes").mkdir()
    rng = np.random.default_rng(0)
    for i in range(4):
        ep = _episode(rng, 96)
        meta = {"task": "DriveSim-LaneKeep-v0", "town": "Town01" if i < 3 else "Town02", "start": 1, "seed": i,
                "steps": 96, "state_layout": []}
        write_episode(root / "episodes" / f"ep{i}.h5", ep["obs"], ep["arrays"], ep["labels"], meta)
    return root


@pytest.fixture(scope="module")
def trained(synthetic_dataset, tmp_path_factory):
    torch.set_num_threads(2)
    paths = select_episodes(synthetic_dataset, towns=["Town01"])
    train_paths, val_paths = split_episodes(paths, 0.34, seed=0)
    assert len(train_paths) == 2 and len(val_paths) == 1 and not set(train_paths) & set(val_paths)
    train = DrivingDataset(train_paths, random_shift_pad=1)
    vals = {"val": DrivingDataset(val_paths), "town": DrivingDataset(select_episodes(synthetic_dataset, towns=["Town02"]))}
    cfg = BCConfig(epochs=12, batch_size=16, lr=2e-3, policy=PolicyConfig(**POLICY))
    out = tmp_path_factory.mktemp("bc_run")
    torch.manual_seed(0)
    from policies.pretrain.driving_model import DrivingModel

    untrained = DrivingModel(train.obs_spec(), cfg.policy)
    before = evaluate(untrained, vals["val"])
    last = train_bc(train, vals, cfg, out, extra={"sensors": {"rgb": {"width": 32}}}, log=lambda _: None)
    return out, before, last


def test_float_frames_stay_half_in_memory_and_reach_the_model_as_float32(synthetic_dataset):
    ds = DrivingDataset(select_episodes(synthetic_dataset, towns=["Town01"]))
    floats = [g for g, v in ds.obs.items() if v.is_floating_point() and g != "state"]
    assert floats and all(ds.obs[g].dtype == torch.float16 for g in floats)
    assert all(ds.obs_spec()[g][1] == torch.float32 for g in floats)
    obs, _, _ = ds.batch(torch.arange(4))
    item, _, _ = ds[0]
    assert all(obs[g].dtype == torch.float32 and item[g].dtype == torch.float32 for g in floats)
    assert torch.equal(obs["state"], ds.obs["state"][:4].float())


def test_loaded_frames_are_each_episodes_own_in_order(synthetic_dataset, tmp_path):
    from drivesim.dataset import read_episode

    paths = select_episodes(synthetic_dataset, towns=["Town01"])
    ds = DrivingDataset(paths)
    episodes = [read_episode(p) for p in paths]
    for g in ds.groups:
        assert torch.equal(ds.obs[g], torch.from_numpy(np.concatenate([ep["obs"][g] for ep in episodes])))
    assert torch.equal(ds.action, torch.from_numpy(np.concatenate([ep["action"] for ep in episodes])).float())
    assert torch.equal(ds.episode_index, torch.cat([torch.full((96,), i) for i in range(len(paths))]))
    # an episode whose frames differ in shape from the others' is named, not silently cut
    rng = np.random.default_rng(3)
    odd = _episode(rng, 8)
    odd["obs"]["depth"] = odd["obs"]["depth"][:, :-1]
    write_episode(tmp_path / "odd.h5", odd["obs"], odd["arrays"], odd["labels"],
                  {"task": "DriveSim-LaneKeep-v0", "town": "Town01", "start": 1, "seed": 9, "steps": 8, "state_layout": []})
    with pytest.raises(ValueError, match="odd.h5: depth frames"):
        DrivingDataset([paths[0], tmp_path / "odd.h5"])


@pytest.mark.slow
def test_bc_loss_falls_and_errors_are_reported_per_label(trained):
    out, before, last = trained
    rows = list(csv.DictReader(open(out / "metrics.csv")))
    print({k: [round(float(r[k]), 3) for r in rows] for k in ("train_action_loss", "train_aux_loss", "val_mae_steer",
                                                              "town_mae_steer", "val_mae_lateral_error")}, before)
    assert float(rows[-1]["train_action_loss"]) < 0.5 * float(rows[0]["train_action_loss"])
    assert float(rows[-1]["train_aux_loss"]) < float(rows[0]["train_aux_loss"])
    assert last["val_mae_steer"] < 0.7 * before["mae_steer"], (before, last)
    assert last["town_mae_steer"] < 0.7 * before["mae_steer"], (before, last)
    assert last["val_mae_lateral_error"] < before["mae_lateral_error"]
    header = (out / "metrics.csv").read_text().splitlines()[0].split(",")
    for key in ("train_action_loss", "train_aux_loss", "val_mae_pedal", "town_mae_steer", "seconds"):
        assert key in header
    assert all(f"val_mae_{k}" in header for k in AUX_LABELS)


@pytest.mark.slow
def test_bc_weights_load_into_sac_by_name(trained):
    out, _, _ = trained
    model, payload = load_bc_model(out / "bc.pt")
    spec = model.spec
    sac = SACActorCritic(spec, 2, **POLICY, pretrained=str(out / "bc.pt"))
    bc = model.policy.state_dict()
    for name, value in sac.state_dict().items():
        if name.startswith("encoder."):
            assert torch.equal(value, bc[name]), name
            assert torch.equal(sac.state_dict()["encoder_target." + name[len("encoder."):]], value)
    assert not torch.equal(sac.actor.net[0].weight, model.policy.actor.net[0].weight)
    with_actor = SACActorCritic(spec, 2, **POLICY, pretrained=str(out / "bc.pt"), pretrained_actor=True)
    assert torch.equal(with_actor.actor.net[0].weight, model.policy.actor.net[0].weight)
    with pytest.raises(BCFileError, match=r"bc\.pt: encoder\.proj\.0\.weight"):
        SACActorCritic(spec, 2, **{**POLICY, "latent_dim": 8}, pretrained=str(out / "bc.pt"))
    assert payload["sensors"] == {"rgb": {"width": 32}}


@pytest.mark.slow
def test_bc_policy_acts_through_resolve_policy(trained, synthetic_dataset):
    from policies.evaluation import BCPolicy, resolve_policy

    out, _, _ = trained
    spec = resolve_policy(str(out / "bc.pt"))
    assert isinstance(spec.policy, BCPolicy) and spec.env_kwargs == {"sensors": {"rgb": {"width": 32}}}
    obs, _, _ = DrivingDataset(select_episodes(synthetic_dataset)[:1]).batch(torch.arange(4))

    class Env:
        unwrapped = type("U", (), {"device": torch.device("cpu")})()

    action = spec.policy(obs, Env())
    assert action.shape == (4, 2) and action.abs().max() <= 1.0
    rebuild, args = spec.policy.__reduce__()  # what a spawned worker gets: the path, loaded again safely
    assert rebuild(*args).path == spec.policy.path


class _Exploit:
    def __reduce__(self):
        return (os.system, (f"touch {os.environ['BC_MARKER']}",))


def test_a_crafted_bc_file_is_refused_without_running_code(tmp_path, monkeypatch):
    marker = tmp_path / "ran"
    monkeypatch.setenv("BC_MARKER", str(marker))
    evil = tmp_path / "bc.pt"
    torch.save({"format": "drivesim-bc/1", "payload": _Exploit()}, evil)
    with pytest.raises(BCFileError, match=r"bc.pt: refused: loading it would call posix.system"):
        read_bc_file(evil)
    assert not marker.exists()


def test_pretrained_path_and_actor_flag_are_checked_at_load_time(tmp_path):
    with pytest.raises(ValueError, match="policy.pretrained: no such file"):
        train_config({"policy": {"pretrained": str(tmp_path / "none.pt")}})
    with pytest.raises(ValueError, match="policy.pretrained_actor: needs policy.pretrained"):
        train_config({"policy": {"pretrained_actor": True}})


@pytest.mark.slow
def test_a_dagger_driver_with_other_sensors_is_refused_before_collection(trained, tmp_path, capsys):
    from policies.evaluation import BCPolicy, driver_policy
    from drivesim.cli import dataset as dataset_cli

    bc = str(trained[0] / "bc.pt")
    assert isinstance(driver_policy(bc, {"rgb": {"width": 32}}), BCPolicy)
    with pytest.raises(ValueError, match="bc.pt was trained with other sensors"):
        driver_policy(bc, {"rgb": {"width": 64}})
    with pytest.raises(ValueError, match="needs no DAgger"):
        driver_policy("expert")
    assert dataset_cli.main([f"driver.policy={bc}", "--out", str(tmp_path / "ds")]) == 2
    assert "trained with other sensors" in capsys.readouterr().err
    assert not (tmp_path / "ds").exists()  # refused before the folder (or any scene) was made


def test_pretrain_takes_several_dataset_folders_and_keeps_config_items(tmp_path):
    from drivesim.cli.pretrain_driving import parse_args

    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    args = parse_args(["--data", str(tmp_path / "a"), str(tmp_path / "b"), "epochs=2", "--out", str(tmp_path / "o")])
    assert args.data == [tmp_path / "a", tmp_path / "b"] and args.items == ["epochs=2"]


def test_balanced_sampling_draws_rare_actions_more_often():
    from policies.pretrain.driving_train import action_balance_weights

    action = torch.zeros(1000, 2)
    action[:50, 1] = 1.0  # full throttle in 5 % of the frames
    action[50:60, 1] = -1.0  # hard braking in 1 %
    shares = []
    for power in (0.0, 0.5, 1.0):
        w = action_balance_weights(action, bins=8, power=power)
        assert w.shape == (1000,) and float(w.mean()) == pytest.approx(1.0)
        shares.append(float(w[:60].sum() / w.sum()))
    assert shares[0] == pytest.approx(0.06)
    assert shares[0] < shares[1] < shares[2] == pytest.approx(2 / 3)  # power 1: each of 3 bins drawn equally
    assert float(action_balance_weights(action, 8, 1.0)[50]) > float(action_balance_weights(action, 8, 1.0)[0])


def test_steer_only_balancing_up_weights_sharp_steering_and_not_braking():
    from policies.pretrain.driving_train import action_balance_weights

    action = torch.zeros(1000, 2)
    action[:20, 0] = 0.9  # a sharp bend in 2 % of the frames
    action[20:70, 1] = -1.0  # hard braking in 5 %, steering straight
    w = action_balance_weights(action, bins=8, power=1.0, dims=("steer",))
    assert float(w[:20].sum() / w.sum()) == pytest.approx(0.5)  # two steering bins, drawn equally
    assert float(w[20]) == pytest.approx(float(w[100]))  # braking is not favoured over cruising
    joint = action_balance_weights(action, bins=8, power=1.0)
    assert float(joint[20]) > float(joint[100])


@pytest.mark.parametrize("item, key", [("balance_power=1.5", "balance_power"), ("balance_power=-0.1", "balance_power"),
                                       ("balance_bins=1", "balance_bins"), ("balance_powr=0.5", "balance_powr"),
                                       ("balance_actions=[brake]", "balance_actions"),
                                       ("balance_actions=[]", "balance_actions")])
def test_bad_pretrain_items_are_refused_in_one_line_naming_the_key(item, key, synthetic_dataset, tmp_path, capsys):
    from drivesim.cli.pretrain_driving import main

    assert main(["--data", str(synthetic_dataset), "--out", str(tmp_path / "o"), item]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and key in err and "Traceback" not in err


@pytest.mark.parametrize("town, flag, message", [
    ("random:2000004", "--data", "val-split town; it may only be validated on (--val-data)"),
    ("random:1000001", "--data", "test-split town; it is read only to report"),
    ("random:1000001", "--val-data", "test-split town; it is read only to report")])
def test_bc_never_trains_on_a_held_out_town_nor_validates_on_a_test_town(town, flag, message, synthetic_dataset,
                                                                        tmp_path, capsys):
    from drivesim.cli.pretrain_driving import main

    held = tmp_path / "held" / "episodes"
    held.mkdir(parents=True)
    ep = _episode(np.random.default_rng(1), 8)
    write_episode(held / "ep.h5", ep["obs"], ep["arrays"], ep["labels"],
                  {"task": "DriveSim-LaneKeep-v0", "town": town, "start": 1, "seed": 0, "steps": 8, "state_layout": []})
    data = [str(synthetic_dataset), str(held.parent)] if flag == "--data" else [str(synthetic_dataset)]
    val = ["--val-data", str(held.parent)] if flag == "--val-data" else []
    assert main(["--data", *data, *val, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"{flag}: " in err and message in err
    assert not (tmp_path / "o" / "bc.pt").exists()


def test_balanced_training_runs_and_draws_by_weight(synthetic_dataset, tmp_path, monkeypatch):
    drawn = []
    real = torch.multinomial
    monkeypatch.setattr(torch, "multinomial", lambda *a, **k: drawn.append(a[1]) or real(*a, **k))
    train = DrivingDataset(select_episodes(synthetic_dataset, towns=["Town01"]))
    cfg = BCConfig(epochs=1, max_updates=2, batch_size=8, balance_power=0.5, policy=PolicyConfig(**POLICY))
    last = train_bc(train, {}, cfg, tmp_path, log=lambda _: None)
    assert drawn == [len(train)] and last["updates"] == 2 and (tmp_path / "bc.pt").is_file()




@pytest.fixture(scope="module")
def command_dataset(tmp_path_factory):
    """Two episodes recorded with the command-mode state: column i holds the value i."""
    import yaml

    root = tmp_path_factory.mktemp("bc_command_data")
    (root / "episodes").mkdir()
    rng = np.random.default_rng(1)
    for i in range(2):
        ep = _episode(rng, 24)
        ep["obs"]["state"] = np.tile(np.arange(8, dtype=np.float32), (24, 1))
        meta = {"task": "DriveSim-Follow-v0", "town": "Town01", "start": 1, "seed": i, "steps": 24,
                "state_layout": COMMAND_LAYOUT}
        write_episode(root / "episodes" / f"ep{i}.h5", ep["obs"], ep["arrays"], ep["labels"], meta)
    sensors = {"rgb": {"width": 32, "height": 32}, "depth": {"width": 32, "height": 32},
               "lidar": {"num_points": 128}, "state": {"route": "command"}}
    (root / "dataset.yaml").write_text(yaml.safe_dump({"sensors": sensors}))
    return root


def test_select_state_keeps_the_named_columns_in_order(command_dataset):
    from drivesim.dataset import ShardError, read_episode, select_state

    path = sorted((command_dataset / "episodes").iterdir())[0]
    ep = read_episode(path)
    select_state(ep, ["speed", "steering", "junction_distance"], path)
    assert ep["obs"]["state"][0].tolist() == [0.0, 1.0, 7.0]
    assert ep["meta"]["state_layout"] == ["speed", "steering", "junction_distance"]
    with pytest.raises(ShardError, match=r"ep0\.h5: its state has no 'waypoint0_x'"):
        select_state(read_episode(path), ["speed", "waypoint0_x"], path)
    unnamed = read_episode(path)
    unnamed["meta"]["state_layout"] = []  # an older dataset: used as it is where the width fits
    select_state(unnamed, COMMAND_LAYOUT, path)
    assert unnamed["obs"]["state"].shape[1] == 8
    with pytest.raises(ShardError, match="names no entries"):
        select_state(unnamed, ["speed"], path)


def _narrowed_bc(data, out):
    """A tiny BC model trained on ``data`` without the state's acceleration; its file."""
    from drivesim.cli.pretrain_driving import main

    assert main(["--data", str(data), "--out", str(out), "max_updates=2", "val_fraction=0",
                 f"policy.fusion_overrides={TINY_FUSION}".replace("'", '"'), "policy.latent_dim=16",
                 "sensors.state.ego=[speed,steering]"]) == 0
    return out / "bc.pt"


def test_pretrain_narrows_the_state_by_name_and_records_it(command_dataset, tmp_path):
    """``sensors.state.ego=[speed,steering]`` trains on the datasets' state less the acceleration;
    the BC file's sensors and layout say so, and its policy builds a 7-entry state env."""
    model, payload = load_bc_model(_narrowed_bc(command_dataset, tmp_path / "bc"))
    assert payload["state_layout"] == [n for n in COMMAND_LAYOUT if n != "acceleration"]
    assert payload["sensors"]["state"] == {"route": "command", "ego": ["speed", "steering"]}
    from drivesim.sensors.suite import SensorSuiteConfig

    assert SensorSuiteConfig.from_dict(payload["sensors"]).state.dim == 7
    with torch.no_grad():
        obs = {"rgb": torch.zeros(1, 32, 32, 3, dtype=torch.uint8), "depth": torch.ones(1, 32, 32),
               "lidar": torch.zeros(1, 128, 3), "state": torch.zeros(1, 7)}
        assert model.act_inference(obs).shape == (1, 2)


def test_sac_refuses_a_bc_file_of_other_sensors_in_one_line(command_dataset, tmp_path, capsys):
    """Loaded into a run whose env keeps the acceleration, the narrowed model is refused by name."""
    from policies.rl.bc_file import BCFileError
    from policies.rl.resume_check import check_pretrained_sensors
    from drivesim.cli.train import main

    path = _narrowed_bc(command_dataset, tmp_path / "bc")
    _, payload = load_bc_model(path)
    check_pretrained_sensors(str(path), {"sensors": payload["sensors"]})
    with pytest.raises(BCFileError, match=r"sensors\.state; first: sensors\.state\.ego"):
        check_pretrained_sensors(str(path), {"sensors": {**payload["sensors"], "state": {"route": "command"}}})
    assert main(["lanekeep_cmd_cpu", f"train.policy.pretrained={path}", "train.prior_data.paths=[]",
                 "train.prior_data.critic_updates=0", f"experiment.run_dir={tmp_path / 'runs'}"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("drivesim-train: error: train.policy.pretrained:") and "sensors.state" in err[0]


@pytest.mark.parametrize("item, message", [("sensors.rgb.width=16", "sensors.rgb: differs from the datasets'"),
                                           ("sensors.state.route=waypoints", "its state has no 'waypoint0_x'")])
def test_pretrain_refuses_sensors_the_datasets_cannot_give(item, message, command_dataset, tmp_path, capsys):
    from drivesim.cli.pretrain_driving import main

    assert main(["--data", str(command_dataset), "--out", str(tmp_path / "o"), "max_updates=1", item]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err and "Traceback" not in err
