"""Turn raw sensor arrays into the tensors the encoders expect.

Accepted layouts (a leading batch dimension is optional; numpy arrays are accepted too):

- RGB: ``(B, H, W, 3)`` channels-last as an environment returns it, or ``(B, 3, H, W)``;
  ``uint8`` in [0, 255] or float in [0, 1]. Output: float ``(B, 3, S, S)``, resized to the
  encoder's ``image_size`` and normalised with its mean / std.
- Depth: ``(B, H, W)``, ``(B, 1, H, W)`` or ``(B, H, W, 1)`` float metres; a stack of C frames
  ``(B, C, H, W)`` (batched). Non-finite values (no hit) and values beyond ``max_depth`` become
  ``max_depth``. Output: float ``(B, C, S, S)`` in [0, 1] (depth / max_depth).
- LiDAR: ``(B, N, D)`` with xyz in the first three columns (extra columns such as intensity are
  dropped). Output: float ``(B, num_points, 3)``: randomly subsampled when N > num_points,
  padded with randomly repeated points when N < num_points (paper 3.1.3), then normalised.
"""
from __future__ import annotations

from typing import Any

import numpy as np
import torch
import torch.nn.functional as F


def as_tensor(x: Any, device: torch.device | None = None) -> torch.Tensor:
    """numpy / tensor -> tensor on ``device`` (no copy when already there)."""
    if isinstance(x, np.ndarray):
        x = torch.from_numpy(np.ascontiguousarray(x))
    if not isinstance(x, torch.Tensor):
        raise TypeError(f"expected a tensor or numpy array, got {type(x).__name__}")
    return x.to(device) if device is not None else x


def _resize(x: torch.Tensor, size: int) -> torch.Tensor:
    if x.shape[-2:] == (size, size):
        return x
    # antialias so that shrinking a 320 px env image for the cpu config does not alias
    return F.interpolate(x, size=(size, size), mode="bilinear", align_corners=False,
                         antialias=x.shape[-1] > size or x.shape[-2] > size)


def prepare_rgb(x: Any, size: int, mean: torch.Tensor, std: torch.Tensor) -> torch.Tensor:
    """RGB image batch (see module doc) -> normalised float ``(B, 3, size, size)``."""
    x = as_tensor(x, mean.device)
    if x.dim() == 3:
        x = x.unsqueeze(0)
    if x.dim() != 4:
        raise ValueError(f"rgb: expected (B, H, W, 3) or (B, 3, H, W), got shape {tuple(x.shape)}")
    if x.shape[-1] == 3 and x.shape[1] != 3:
        x = x.permute(0, 3, 1, 2)
    elif x.shape[1] != 3:
        raise ValueError(f"rgb: no channel axis of size 3 in shape {tuple(x.shape)}")
    if x.dtype == torch.uint8:
        x = x.float().div_(255.0)
    else:
        x = x.float()
    x = _resize(x.contiguous(), size)
    return (x - mean.view(1, 3, 1, 1)) / std.view(1, 3, 1, 1)


def prepare_depth(x: Any, size: int, max_depth: float, device: torch.device | None = None,
                  channels: int = 1) -> torch.Tensor:
    """Depth batch in metres (see module doc) -> float ``(B, channels, size, size)`` in [0, 1]."""
    x = as_tensor(x, device).float()
    if channels == 1:
        if x.dim() == 2:
            x = x.unsqueeze(0)
        if x.dim() == 4 and x.shape[-1] == 1 and x.shape[1] != 1:
            x = x.squeeze(-1)
        if x.dim() == 3:
            x = x.unsqueeze(1)
    if x.dim() != 4 or x.shape[1] != channels:
        want = "(B, H, W) or (B, 1, H, W)" if channels == 1 else f"(B, {channels}, H, W) ({channels} stacked frames)"
        raise ValueError(f"depth: expected {want}, got shape {tuple(x.shape)}")
    x = torch.nan_to_num(x, nan=max_depth, posinf=max_depth, neginf=0.0).clamp_(0.0, max_depth)
    return _resize(x / max_depth, size)


def resample_points(points: torch.Tensor, n: int, generator: torch.Generator | None = None) -> torch.Tensor:
    """Random subset of ``n`` points (N > n) or all points plus random repeats (N < n)."""
    b, num, _ = points.shape
    if num == n:
        return points
    dev = points.device
    if num > n:
        # a random permutation per cloud, first n of it: sampling without replacement
        keys = torch.rand(b, num, generator=generator, device=dev)
        idx = keys.topk(n, dim=1, sorted=False).indices
    else:
        extra = torch.randint(0, num, (b, n - num), generator=generator, device=dev)
        idx = torch.cat([torch.arange(num, device=dev).expand(b, num), extra], dim=1)
    return points.gather(1, idx.unsqueeze(-1).expand(-1, -1, points.shape[-1]))


def normalize_points(xyz: torch.Tensor, mode: str, range_m: float) -> torch.Tensor:
    """"unit_sphere": centre on the centroid, scale by the farthest point; "ego": xyz / range_m."""
    if mode == "ego":
        return xyz / range_m
    centred = xyz - xyz.mean(dim=1, keepdim=True)
    scale = centred.norm(dim=-1).amax(dim=1).clamp_min(1e-6)
    return centred / scale.view(-1, 1, 1)


def prepare_points(x: Any, n: int, mode: str, range_m: float, generator: torch.Generator | None = None,
                   device: torch.device | None = None) -> torch.Tensor:
    """LiDAR batch (see module doc) -> float ``(B, n, 3)``, resampled and normalised."""
    x = as_tensor(x, device).float()
    if x.dim() == 2:
        x = x.unsqueeze(0)
    if x.dim() != 3 or x.shape[-1] < 3:
        raise ValueError(f"lidar: expected (B, N, 3+), got shape {tuple(x.shape)}")
    if x.shape[1] == 0:
        raise ValueError("lidar: point cloud has no points")
    xyz = torch.nan_to_num(x[..., :3].contiguous())
    return normalize_points(resample_points(xyz, n, generator), mode, range_m)
