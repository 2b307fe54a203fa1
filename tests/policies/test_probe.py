"""drivesim-eval probe: a BC model's offline errors by driving situation, on frames whose
situation is known."""
import json

import numpy as np
import pytest
import torch
import yaml

from drivesim.dataset import write_episode
from drivesim.evaluation.places import BEND_CURVATURE
from policies.pretrain.driving import DrivingDataset, select_episodes
from policies.pretrain.driving_model import DrivingModel
from policies.pretrain.driving_train import predictions
from policies.pretrain.probe import probe, situations
from policies.rl.config import PolicyConfig
from tests.policies.helpers import TINY_BC_POLICY, synthetic_episode

# 40 frames a situation: straight follow, a follow bend (from standstill), a hard-steering follow bend, a left
# turn (braking)
SITUATION_OF = np.repeat(np.arange(4), 40)


@pytest.fixture(scope="module")
def probed(tmp_path_factory):
    root = tmp_path_factory.mktemp("probe_data")
    (root / "episodes").mkdir()
    ep = synthetic_episode(np.random.default_rng(0), len(SITUATION_OF))
    ep["labels"]["curvature_ahead"] = np.array([0.0, 2 * BEND_CURVATURE, -2 * BEND_CURVATURE, 0.05],
                                               np.float32)[SITUATION_OF]
    ep["labels"]["command"] = np.array([0, 0, 0, 1])[SITUATION_OF]
    ep["arrays"]["action"][:, 0] = np.array([0.0, 0.3, -0.8, 0.6], np.float32)[SITUATION_OF]
    ep["arrays"]["action"][:, 1] = np.array([0.3, 0.3, 0.3, -0.5], np.float32)[SITUATION_OF]
    ep["labels"]["speed"] = np.array([5.0, 0.0, 5.0, 5.0], np.float32)[SITUATION_OF]
    write_episode(root / "episodes" / "ep0.h5", ep["obs"], ep["arrays"], ep["labels"],
                  {"task": "DriveSim-Navigate-v0", "town": "random:2000900", "start": "random", "seed": 0,
                   "steps": len(SITUATION_OF), "state_layout": []})
    ds = DrivingDataset(select_episodes(root))
    torch.manual_seed(0)
    model = DrivingModel(ds.obs_spec(), PolicyConfig(**TINY_BC_POLICY), label_stats={"curvature_ahead": (0.0, 0.05)})
    return root, model, ds


def test_situations_split_frames_by_command_curvature_and_steering():
    labels = {"command": np.array([0, 0, 0, 1, 3, 2]), "curvature_ahead": np.array([0.0, 0.05, -0.05, 0.0, 0.1, 0.0]),
              "speed": np.array([0.0, 0.0, 3.0, 3.0, 3.0, 0.0])}
    action = np.array([[0.0, 0.5], [0.2, 0.1], [-0.7, 0.5], [0.6, 0], [-0.6, -0.1], [0.0, -0.9]])
    masks = situations(labels, action)
    assert [np.flatnonzero(masks[k]).tolist() for k in masks] == [[0, 1, 2, 3, 4, 5], [0], [1, 2], [2], [3, 4], [5],
                                                                  [0]]
    labels["light_red"] = np.array([1.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    lights = situations(labels, action)
    assert np.flatnonzero(lights["standing at a red light"]).tolist() == [0, 5]
    assert not lights["standing start, no red light"].any()  # frame 0 pulls away but its light is red
    labels["light_red"][0] = 0.0
    assert np.flatnonzero(situations(labels, action)["standing start, no red light"]).tolist() == [0]


def test_probe_errors_are_those_of_the_models_own_predictions(probed):
    _, model, ds = probed
    out = probe(model, ds)
    assert [out[k]["frames"] for k in out] == [160, 40, 80, 40, 40, 40, 40]
    predicted, aux = predictions(model, ds)
    bend = slice(40, 120)
    expert = ds.action[bend, 0].numpy()
    assert out["follow, bend"]["steer_mae"] == pytest.approx(float(np.abs(predicted[bend, 0] - expert).mean()),
                                                            rel=1e-5)
    assert out["follow, bend"]["steer_ratio"] == pytest.approx(
        float(np.abs(predicted[bend, 0]).mean() / np.abs(ds.action[bend, 0].numpy()).mean()), rel=1e-5)
    assert out["turn"]["curvature_ratio"] == pytest.approx(float(np.abs(aux["curvature_ahead"][120:]).mean()) / 0.05,
                                                           rel=1e-4)
    assert out["expert brakes"]["pedal_sign"] == pytest.approx(float(np.mean(predicted[120:, 1] < 0)))
    assert out["expert brakes"]["pedal_mae"] == pytest.approx(float(np.abs(predicted[120:, 1] + 0.5).mean()), rel=1e-5)
    assert out["standing start"]["pedal_sign"] == pytest.approx(float(np.mean(predicted[40:80, 1] > 0)))
    assert out["follow, straight"]["steer_ratio"] is None and "curvature_ratio" not in out["follow, straight"]


def test_the_command_probes_own_validation_and_given_data(probed, tmp_path, capsys):
    from drivesim.cli.eval_probe import main

    root, model, _ = probed
    model.save(tmp_path / "bc" / "bc.pt")
    own_val = {"val_episodes": [str(root / "episodes" / "ep0.h5")]}
    (tmp_path / "bc" / "pretrain.yaml").write_text(yaml.safe_dump(own_val))
    assert main([str(tmp_path / "bc" / "bc.pt"), "--own-val", "--data", f"heldout={root}", "--out",
                 str(tmp_path / "p")]) == 0
    result = json.loads((tmp_path / "p" / "probe.json").read_text())
    assert list(result) == ["own validation episodes", "heldout"]
    assert result["heldout"] == result["own validation episodes"]  # the same frames, the same figures
    assert "| follow, bend | 80 |" in capsys.readouterr().out
    assert main([str(tmp_path / "bc" / "bc.pt"), "--data", "no-label"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--data: 'no-label' is not LABEL=DIR" in err
    assert main([str(root / "episodes" / "ep0.h5"), "--data", f"x={root}"]) == 2


def test_the_probe_reads_the_path_head_against_the_derived_path(tmp_path):
    """An expert episode with speed and steering in its state has the path labels; the probe's path
    ratio on a bend is the head's mean magnitude over the label's."""
    from tests.policies.helpers import COMMAND_LAYOUT

    (tmp_path / "episodes").mkdir()
    ep = synthetic_episode(np.random.default_rng(1), len(SITUATION_OF))
    ep["labels"]["curvature_ahead"] = np.full(len(SITUATION_OF), 2 * BEND_CURVATURE, np.float32)
    ep["labels"]["command"] = np.zeros(len(SITUATION_OF), np.int64)
    ep["obs"]["state"][:, 0] = 5.0  # a steady left-hand circle: speed and wheel angle in the state
    ep["obs"]["state"][:, 1] = 0.1
    write_episode(tmp_path / "episodes" / "ep0.h5", ep["obs"], ep["arrays"], ep["labels"],
                  {"task": "DriveSim-Navigate-v0", "town": "random:2000900", "start": "random", "seed": 0,
                   "steps": len(SITUATION_OF), "state_layout": COMMAND_LAYOUT})
    ds = DrivingDataset(select_episodes(tmp_path))
    torch.manual_seed(0)
    model = DrivingModel(ds.obs_spec(), PolicyConfig(**TINY_BC_POLICY), aux_labels=("path_lateral_15m",),
                         label_stats={"path_lateral_15m": (1.0, 2.0)})
    out = probe(model, ds)
    _, aux = predictions(model, ds)
    label = ds.labels["path_lateral_15m"].numpy()
    assert label[0] > 1.0  # 15 m into a circle of radius 27 m, about 4 m to the left
    assert out["follow, bend"]["path_ratio"] == pytest.approx(
        float(np.abs(aux["path_lateral_15m"]).mean() / np.abs(label).mean()), rel=1e-4)
    assert "path_lateral_15m_mae" in out["all"] and "path_ratio" not in out["all"]
