"""The fast forms inside a SAC update move the weights as their textbook forms do: the fused
channel attention of RTA (against the explicit softmax map) and the gathered random shift
(against DrQ's pad + grid_sample)."""
from __future__ import annotations

import math

import torch
import torch.nn.functional as F

from policies.fusion import rta
from policies.rl import augment
from tests.rl.test_sac_units import _alg, _batch


def explicit_channel_attention(q: torch.Tensor, k: torch.Tensor, v: torch.Tensor, scale: float) -> torch.Tensor:
    attn = torch.softmax(q.unsqueeze(2) * k.unsqueeze(1) * scale, dim=-1)  # (B, C, C)
    return torch.bmm(attn, v.unsqueeze(2)).squeeze(2)


def grid_sample_shift(x: torch.Tensor, pad: int) -> torch.Tensor:
    """DrQ's random shift: replicate padding, then bilinear sampling at whole-pixel offsets."""
    b, _, h, w = x.shape
    padded = F.pad(x.float(), (pad, pad, pad, pad), mode="replicate")
    hp, wp = h + 2 * pad, w + 2 * pad
    ys = torch.linspace(-1.0 + 1.0 / hp, 1.0 - 1.0 / hp, hp)[:h]
    xs = torch.linspace(-1.0 + 1.0 / wp, 1.0 - 1.0 / wp, wp)[:w]
    gy, gx = torch.meshgrid(ys, xs, indexing="ij")
    base = torch.stack([gx, gy], dim=-1).unsqueeze(0).expand(b, h, w, 2)
    shift = torch.randint(0, 2 * pad + 1, (b, 1, 1, 2)).float() * torch.tensor([2.0 / wp, 2.0 / hp])
    out = F.grid_sample(padded, base + shift, padding_mode="zeros", align_corners=False)
    return out if x.is_floating_point() else out.round().to(x.dtype)


def _one_sgd_update(alg, batch) -> list[torch.Tensor]:
    """Parameters after one update with plain SGD: Adam's first step is lr * sign(grad), which
    would turn float rounding in a near-zero gradient into a whole step."""
    alg.critic_optimizer = torch.optim.SGD(alg.policy.critic_parameters(), lr=0.1)
    alg.actor_optimizer = torch.optim.SGD(list(alg.policy.actor.parameters()), lr=0.1)
    alg.alpha_optimizer = torch.optim.SGD([alg.log_alpha], lr=0.1)
    torch.manual_seed(1)
    alg.update(batch)
    return [p.detach().clone() for p in alg.policy.parameters()]


def test_the_fast_update_moves_the_weights_as_the_textbook_one(monkeypatch):
    batch = _batch()
    fast_alg = _alg(random_shift_pad=2)
    assert fast_alg.policy.encoder.fusion.rta is not None  # the tiny fusion model has RTA
    fast = _one_sgd_update(fast_alg, batch)
    monkeypatch.setattr(rta, "channel_attention", explicit_channel_attention)
    monkeypatch.setattr(augment, "random_shift", grid_sample_shift)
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
    torch.testing.assert_close(gathered, grid_sample_shift(x, 3), rtol=0, atol=1e-4 * math.sqrt(40))
