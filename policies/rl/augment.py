"""Random-shift augmentation of image observations (DrQ, Kostrikov et al. 2020)."""
from __future__ import annotations

from typing import Mapping

import torch
import torch.nn.functional as F


def random_shift(x: torch.Tensor, pad: int) -> torch.Tensor:
    """Shift each image of ``x`` (B, C, H, W) float by up to ±``pad`` px, edges replicated.

    Uses one ``grid_sample`` with integer offsets, which is the same as pad-and-random-crop but
    batched without a Python loop.
    """
    b, _, h, w = x.shape
    x = F.pad(x, (pad, pad, pad, pad), mode="replicate")
    hp, wp = h + 2 * pad, w + 2 * pad
    ys = torch.linspace(-1.0 + 1.0 / hp, 1.0 - 1.0 / hp, hp, device=x.device)[:h]
    xs = torch.linspace(-1.0 + 1.0 / wp, 1.0 - 1.0 / wp, wp, device=x.device)[:w]
    gy, gx = torch.meshgrid(ys, xs, indexing="ij")
    base = torch.stack([gx, gy], dim=-1).unsqueeze(0).expand(b, h, w, 2)
    shift = torch.randint(0, 2 * pad + 1, (b, 1, 1, 2), device=x.device).float()
    shift = shift * torch.tensor([2.0 / wp, 2.0 / hp], device=x.device)
    return F.grid_sample(x, base + shift, padding_mode="zeros", align_corners=False)


def augment_images(obs: Mapping[str, torch.Tensor], pad: int) -> dict[str, torch.Tensor]:
    """Random-shift ``rgb`` ((B,H,W,3) uint8 -> (B,3,H,W) float in [0,1]) and ``depth`` ((B,H,W) ->
    (B,1,H,W)); other groups pass through. RGB and depth get independent shifts."""
    out = dict(obs)
    if pad <= 0:
        return out
    if "rgb" in obs:
        rgb = obs["rgb"]
        x = rgb.permute(0, 3, 1, 2).float() / 255.0 if rgb.shape[-1] == 3 else rgb.float()
        out["rgb"] = random_shift(x, pad)
    if "depth" in obs:
        d = obs["depth"].float()
        d = d.unsqueeze(1) if d.dim() == 3 else d
        # inf (no hit) would turn into NaN inside the interpolation; the encoders clip to their range
        out["depth"] = random_shift(torch.nan_to_num(d, nan=1e4, posinf=1e4), pad)
    return out
