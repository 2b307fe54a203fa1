"""The textbook forms of the update's fast paths, kept to check and to time them against:
RTA's channel attention as the explicit softmax map, and DrQ's random shift as pad +
``grid_sample``. :func:`textbook_forms` swaps them in (tests/rl/test_update_equivalence.py,
``drivesim-bench sac --textbook``)."""
from __future__ import annotations

import contextlib
from typing import Iterator

import torch
import torch.nn.functional as F

from policies.fusion import rta
from policies.rl import augment


def explicit_channel_attention(q: torch.Tensor, k: torch.Tensor, v: torch.Tensor, scale: float) -> torch.Tensor:
    """Eq. 9 as written: the (B, C, C) map ``softmax(q k^T * scale)`` times ``v``."""
    attn = torch.softmax(q.unsqueeze(2) * k.unsqueeze(1) * scale, dim=-1)
    return torch.bmm(attn, v.unsqueeze(2)).squeeze(2)


def grid_sample_shift(x: torch.Tensor, pad: int) -> torch.Tensor:
    """DrQ's random shift: replicate padding, then bilinear sampling at whole-pixel offsets
    (the same random draw as :func:`policies.rl.augment.random_shift`)."""
    b, _, h, w = x.shape
    padded = F.pad(x.float(), (pad, pad, pad, pad), mode="replicate")
    hp, wp = h + 2 * pad, w + 2 * pad
    ys = torch.linspace(-1.0 + 1.0 / hp, 1.0 - 1.0 / hp, hp, device=x.device)[:h]
    xs = torch.linspace(-1.0 + 1.0 / wp, 1.0 - 1.0 / wp, wp, device=x.device)[:w]
    gy, gx = torch.meshgrid(ys, xs, indexing="ij")
    base = torch.stack([gx, gy], dim=-1).unsqueeze(0).expand(b, h, w, 2)
    shift = torch.randint(0, 2 * pad + 1, (b, 1, 1, 2), device=x.device).float()
    shift = shift * torch.tensor([2.0 / wp, 2.0 / hp], device=x.device)
    out = F.grid_sample(padded, base + shift, padding_mode="zeros", align_corners=False)
    return out if x.is_floating_point() else out.round().to(x.dtype)


@contextlib.contextmanager
def textbook_forms() -> Iterator[None]:
    """Within the block, RTA and the random shift run their textbook forms."""
    saved = rta.channel_attention, augment.random_shift
    rta.channel_attention, augment.random_shift = explicit_channel_attention, grid_sample_shift
    try:
        yield
    finally:
        rta.channel_attention, augment.random_shift = saved
