"""The state-reliance probe: shuffling a state entry moves the action exactly as much as the model
reads that entry."""
import numpy as np
import pytest
import torch

from policies.pretrain.state_reliance import ROUTE_BLOCK, markdown, state_blocks, state_reliance

LAYOUT = ("speed", "steering", "acceleration", "target_x", "target_y", "command_follow")


class ReadsAcceleration(torch.nn.Module):
    """A stand-in BC model: pedal = the state's acceleration entry / 4, steering = 0."""

    aux_labels = ()

    def forward(self, obs):
        state = obs["state"]
        return torch.stack([torch.zeros(len(state)), state[:, 2] / 4], 1), {}

    def denormalise(self, preds):
        return {}

    def driving_action(self, action, preds, state):
        return action


class Frames:
    def __init__(self, n: int):
        rng = np.random.default_rng(0)
        self.obs = {"state": torch.as_tensor(rng.normal(size=(n, len(LAYOUT))), dtype=torch.float32)}
        self.action = torch.stack([torch.zeros(n), self.obs["state"][:, 2] / 4], 1)
        self.random_shift_pad = 0
        self.metas = [{"state_layout": list(LAYOUT)}]

    def __len__(self):
        return len(self.action)

    def frames(self, index):
        return {g: v[index] for g, v in self.obs.items()}

    def batch(self, index):
        return self.frames(index), self.action[index], {}


def test_state_blocks_are_each_ego_entry_then_the_route_signal():
    assert state_blocks(LAYOUT) == {"speed": [0], "steering": [1], "acceleration": [2], ROUTE_BLOCK: [3, 4, 5]}
    assert state_blocks(("speed", "target_x")) == {"speed": [0], ROUTE_BLOCK: [1]}


def test_only_the_entry_the_model_reads_moves_its_action():
    ds = Frames(300)
    out = state_reliance(ReadsAcceleration(), ds, LAYOUT)
    assert list(out) == ["as recorded", "speed", "steering", "acceleration", ROUTE_BLOCK]
    assert out["as recorded"]["pedal_change"] == 0.0 and out["as recorded"]["pedal_mae"] == pytest.approx(0.0)
    for block in ("speed", "steering", ROUTE_BLOCK):
        assert out[block]["pedal_change"] == 0.0 and out[block]["steer_change"] == 0.0
    # a shuffled N(0, 1) column: E|x - x'| / 4 = (2 / sqrt(pi)) / 4 ~ 0.28
    assert 0.2 < out["acceleration"]["pedal_change"] < 0.36
    assert out["acceleration"]["pedal_mae"] == pytest.approx(out["acceleration"]["pedal_change"], rel=1e-5)
    assert "| acceleration | 300 |" in markdown({"val": out})


def test_a_layout_that_does_not_match_the_state_is_refused_and_none_skips():
    ds = Frames(10)
    with pytest.raises(ValueError, match="names 2 entries, the data's state has 6"):
        state_reliance(ReadsAcceleration(), ds, ("speed", "steering"))
    assert state_reliance(ReadsAcceleration(), ds, ()) == {}
