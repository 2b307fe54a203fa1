"""Sensors blinded at test time: the blinded group is held at its episode's first frame, the rest
passes through, ``drivesim-eval --blind`` adds a row per learned policy and sensor, and a sensor
the policy does not read is refused in one line before any episode."""
import numpy as np
import pytest
import torch
import yaml

from drivesim.dataset import write_episode
from policies.blinding import BlindedPolicy, blinded_items, split_blind
from policies.evaluation import BASELINES, policy_label, resolve_policy
from tests.policies.helpers import COMMAND_LAYOUT, synthetic_episode
from tests.rl.helpers import TINY_FUSION


class Recorder:
    def __init__(self):
        self.seen, self.resets = [], []

    def reset_episode(self, seed):
        self.resets.append(seed)

    def __call__(self, obs, env):
        self.seen.append({k: v.clone() for k, v in obs.items()})
        return torch.zeros(1, 2)


def _obs(t):
    return {"rgb": torch.full((1, 2, 2, 3), t, dtype=torch.uint8), "state": torch.full((1, 3), float(t))}


def test_the_blinded_group_is_held_at_the_first_frame_of_each_episode():
    inner = Recorder()
    policy = BlindedPolicy(inner, ["rgb"])
    policy.reset_episode(7)
    for t in (1, 2, 3):
        policy(_obs(t), None)
    policy.reset_episode(8)
    policy(_obs(9), None)
    assert inner.resets == [7, 8]
    assert [int(o["rgb"].max()) for o in inner.seen] == [1, 1, 1, 9]  # held, then the new episode's first
    assert [float(o["state"].max()) for o in inner.seen] == [1.0, 2.0, 3.0, 9.0]  # the others pass through
    assert BlindedPolicy.__getstate__(policy)["_held"] == {}


def test_blind_rows_are_added_for_learned_policies_only():
    items = blinded_items(["expert", "bc=runs/a/bc.pt"], ["rgb", "lidar"], policy_label, BASELINES)
    assert items == ["expert", "bc=runs/a/bc.pt", "bc-blind-rgb=runs/a/bc.pt#blind=rgb",
                     "bc-blind-lidar=runs/a/bc.pt#blind=lidar"]
    assert policy_label(items[2]) == ("bc-blind-rgb", "runs/a/bc.pt#blind=rgb")
    assert split_blind("runs/a/bc.pt#blind=rgb,depth") == ("runs/a/bc.pt", ("rgb", "depth"))


@pytest.fixture(scope="module")
def tiny_bc(tmp_path_factory):
    from drivesim.cli.pretrain_driving import main

    root = tmp_path_factory.mktemp("blind_data")
    (root / "episodes").mkdir()
    ep = synthetic_episode(np.random.default_rng(0), 8)
    write_episode(root / "episodes" / "ep0.h5", ep["obs"], ep["arrays"], ep["labels"],
                  {"task": "DriveSim-LaneKeep-v0", "town": "Town01", "start": 1, "seed": 0, "steps": 8,
                   "state_layout": COMMAND_LAYOUT})
    sensors = {"rgb": {"width": 32, "height": 32}, "depth": {"width": 32, "height": 32}, "lidar": {"num_points": 128},
               "state": {"route": "command"}}
    (root / "dataset.yaml").write_text(yaml.safe_dump({"sensors": sensors}))
    out = root / "bc"
    fusion = f"policy.fusion_overrides={TINY_FUSION}".replace("'", '"')
    assert main(["--data", str(root), "--out", str(out), "max_updates=1", "val_fraction=0", fusion,
                 "policy.latent_dim=16"]) == 0
    return out / "bc.pt"


def test_a_blinded_spec_resolves_and_a_sensor_it_does_not_read_is_refused(tiny_bc, capsys):
    resolved = resolve_policy(f"{tiny_bc}#blind=depth")
    assert isinstance(resolved.policy, BlindedPolicy) and resolved.policy.groups == ("depth",)
    assert "depth blinded" in resolved.source and resolved.env_kwargs == resolve_policy(str(tiny_bc)).env_kwargs
    with pytest.raises(ValueError, match="--blind: 'radar' is not a sensor .* reads"):
        resolve_policy(f"{tiny_bc}#blind=radar")
    with pytest.raises(ValueError, match="--blind: expert reads no sensors"):
        resolve_policy("expert#blind=rgb")
    from drivesim.cli.eval import main

    assert main(["--policy", f"bc={tiny_bc}", "--blind", "radar", "--towns", "Town01", "--starts", "1",
                 "--out", str(tiny_bc.parent / "eval")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("drivesim-eval: error: --blind: 'radar' is not a sensor")
