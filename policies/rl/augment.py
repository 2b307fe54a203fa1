"""Random-shift augmentation of image observations (DrQ, Kostrikov et al. 2020)."""
from __future__ import annotations

from typing import Mapping

import torch


def random_shift(x: torch.Tensor, pad: int) -> torch.Tensor:
    """Shift each image of ``x`` (B, C, H, W) by up to ±``pad`` px, edges replicated.

    Pad-and-random-crop done as one gather: the crop's rows and columns are indices into ``x``
    clamped to its edges (which is what replicate padding adds), so no padded copy is made and
    any dtype (uint8 too) is shifted exactly. The pixels are gathered as rows of the channels-last
    image (a view for the env's (B, H, W, C) images); the result is contiguous (B, C, H, W) of
    ``x``'s dtype, the layout the encoders' convolutions are fastest on.
    """
    b, c, h, w = x.shape
    shift = torch.randint(0, 2 * pad + 1, (b, 2), device=x.device)  # (x, y) offsets into the padded image
    rows = (torch.arange(h, device=x.device) + shift[:, 1:] - pad).clamp_(0, h - 1)  # (B, H)
    cols = (torch.arange(w, device=x.device) + shift[:, :1] - pad).clamp_(0, w - 1)  # (B, W)
    first = torch.arange(b, device=x.device)[:, None, None] * (h * w)
    pixels = (first + rows[:, :, None] * w + cols[:, None, :]).reshape(-1)  # (B * H * W,)
    picked = x.permute(0, 2, 3, 1).reshape(b * h * w, c).index_select(0, pixels)
    return picked.view(b, h, w, c).permute(0, 3, 1, 2).contiguous()


def augment_images(obs: Mapping[str, torch.Tensor], pad: int) -> dict[str, torch.Tensor]:
    """Random-shift ``rgb`` ((B,H,W,3) uint8 -> (B,3,H,W) float in [0,1]) and ``depth`` ((B,H,W) ->
    (B,1,H,W)); other groups pass through. RGB and depth get independent shifts."""
    out = dict(obs)
    if pad <= 0:
        return out
    if "rgb" in obs:
        rgb = obs["rgb"]
        shifted = random_shift(rgb.permute(0, 3, 1, 2) if rgb.shape[-1] == 3 else rgb, pad)
        out["rgb"] = shifted.float().div_(255.0) if rgb.dtype == torch.uint8 else shifted.float()
    if "depth" in obs:
        d = obs["depth"].float()
        d = d.unsqueeze(1) if d.dim() == 3 else d
        # no hit (inf / NaN) as a large finite range, as the encoders clip it
        out["depth"] = random_shift(torch.nan_to_num(d, nan=1e4, posinf=1e4), pad)
    return out
