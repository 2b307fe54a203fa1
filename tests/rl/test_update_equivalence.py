"""The fast forms inside a SAC update move the weights as their textbook forms do: the fused
channel attention of RTA (against the explicit softmax map) and the gathered random shift
(against DrQ's pad + grid_sample)."""
from __future__ import annotations

import torch

from policies.rl import augment
from policies.rl.textbook_forms import grid_sample_shift, textbook_forms
from tests.rl.helpers import fusion_sac as _alg, fusion_sac_batch as _batch, one_sgd_update as _one_sgd_update


def test_the_fast_update_moves_the_weights_as_the_textbook_one():
    batch = _batch()
    fast_alg = _alg(random_shift_pad=2)
    assert fast_alg.policy.encoder.fusion.rta is not None  # the tiny fusion model has RTA
    fast = _one_sgd_update(fast_alg, batch)
    with textbook_forms():
        textbook = _one_sgd_update(_alg(random_shift_pad=2), batch)
    start = [p.detach() for p in _alg().policy.parameters()]
    moved = [(a - b).abs().max().item() for a, b in zip(fast, start)]
    assert sorted(moved)[len(moved) // 2] > 1e-5  # the update moved most tensors by far more than the tolerance
    for a, b in zip(fast, textbook):
        torch.testing.assert_close(a, b, rtol=0, atol=1e-6)


def test_grid_sample_shift_and_the_gathered_shift_agree_on_the_same_draw():
    x = torch.rand(4, 2, 10, 12) * 40
    torch.manual_seed(7)
    gathered = augment.random_shift(x, 3)
    torch.manual_seed(7)
    # values up to 40: the bilinear weights' float rounding at whole-pixel offsets
    torch.testing.assert_close(gathered, grid_sample_shift(x, 3), rtol=0, atol=4e-4)
