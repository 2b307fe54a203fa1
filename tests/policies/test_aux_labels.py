"""``aux_labels``: which labels the BC model's auxiliary heads regress. The BC file records its
heads and loads with them (older files with the default ones); a label the data does not record,
or one that is no regression label, is refused in the parent with one line, exit 2."""
import numpy as np
import pytest
import torch

from drivesim.dataset.shards import read_episode, write_episode
from policies.pretrain.driving import DrivingDataset, select_episodes, stack_labels
from policies.pretrain.driving_model import AUX_LABELS, load_bc_model
from tests.policies.helpers import synthetic_folder
from tests.rl.helpers import TINY_FUSION


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    # synthetic episodes record AUX_LABELS, speed and the command, not light_red
    return synthetic_folder(tmp_path_factory.mktemp("aux"), [("random:0", seed) for seed in range(3)])


def _bc(folder, out, *items):
    from drivesim.cli.pretrain_driving import main

    fusion = f"policy.fusion_overrides={TINY_FUSION}".replace("'", '"')
    return main(["--data", str(folder), "--out", str(out), "max_updates=2", "val_fraction=0", fusion,
                 "policy.latent_dim=16", *items])


def test_the_heads_are_the_configured_labels_and_the_file_loads_with_them(folder, tmp_path):
    assert _bc(folder, tmp_path / "speed", "aux_labels=[lateral_error,speed]") == 0
    model, payload = load_bc_model(tmp_path / "speed" / "bc.pt")
    assert model.aux_labels == ("lateral_error", "speed") and payload["aux_labels"] == ["lateral_error", "speed"]
    assert sorted(model.aux) == ["lateral_error", "speed"]
    assert set(payload["label_stats"]) == {"lateral_error", "speed"}
    # a file written before the key: its heads are the default ones
    assert _bc(folder, tmp_path / "default") == 0
    path = tmp_path / "default" / "bc.pt"
    old = torch.load(path, weights_only=True)
    del old["aux_labels"]
    torch.save(old, path)
    assert load_bc_model(path)[0].aux_labels == AUX_LABELS


@pytest.mark.parametrize("item, message", [
    ("aux_labels=[light_red]", "aux_labels: {ep} does not record 'light_red' (collected before the label existed); "
                               "collect it again or leave the label out"),
    ("aux_labels=[command]", "aux_labels: unknown label 'command' (valid: lateral_error, heading_error, speed, "
                             "junction_distance, lead_distance, lead_relative_speed, curvature_ahead, light_red, "
                             "target_speed, path_lateral_5m, path_lateral_10m, path_lateral_15m, path_lateral_20m)"),
    ("aux_labels=[speed,speed]", "aux_labels: names 'speed' twice"),
])
def test_a_head_the_data_cannot_train_is_refused_before_any_work(folder, tmp_path, capsys, item, message):
    out = tmp_path / "bad"
    assert _bc(folder, out, item) == 2
    first = sorted((folder / "episodes").glob("*.h5"))[0]
    assert capsys.readouterr().err.strip() == "drivesim-pretrain: error: " + message.format(ep=first)
    assert not (out / "bc.pt").exists()


def test_the_path_heads_train_on_expert_episodes_and_a_dagger_episode_is_refused_naming_why(tmp_path, capsys):
    data = synthetic_folder(tmp_path / "data", [("random:0", seed) for seed in range(3)])
    assert _bc(data, tmp_path / "path", "aux_labels=[lateral_error,path_lateral_10m]") == 0
    assert load_bc_model(tmp_path / "path" / "bc.pt")[0].aux_labels == ("lateral_error", "path_lateral_10m")
    first = sorted((data / "episodes").glob("*.h5"))[0]
    ep = read_episode(first)
    write_episode(first, ep["obs"], {k: ep[k] for k in ("action", "applied_action", "noisy", "reward")},
                  {k: v for k, v in ep["labels"].items() if not k.startswith("path_")},
                  {**ep["meta"], "driver": "runs/bc.pt", "expert_driven_fraction": 0.5})
    capsys.readouterr()
    assert _bc(data, tmp_path / "bad", "aux_labels=[path_lateral_10m]") == 2
    assert f"aux_labels: {first} has no 'path_lateral_10m' (a path label: only episodes the expert drove " \
           "throughout" in capsys.readouterr().err


def test_mixed_data_keeps_the_labels_every_episode_records(folder):
    paths = select_episodes(folder)
    episodes = [{"labels": {"speed": np.zeros(2, np.float32), "light_red": np.ones(2, np.float32)}},
                {"labels": {"speed": np.ones(3, np.float32)}}]
    labels = stack_labels(episodes)
    assert list(labels) == ["speed"] and labels["speed"].tolist() == [0, 0, 1, 1, 1]
    assert "light_red" not in DrivingDataset(paths).labels and "speed" in DrivingDataset(paths).labels
