"""Batched 2-D oriented-box overlap (separating-axis test) in torch.

Vehicles are kinematic, and PhysX reports no kinematic–kinematic contacts, so collisions
(ego vs NPCs, ego vs static obstacles) are decided geometrically on footprints.
"""
from __future__ import annotations

import torch


def box_axes(yaw: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    c, s = torch.cos(yaw), torch.sin(yaw)
    return torch.stack([c, s], -1), torch.stack([-s, c], -1)


def obb_overlap(c1: torch.Tensor, yaw1: torch.Tensor, h1: torch.Tensor,
                c2: torch.Tensor, yaw2: torch.Tensor, h2: torch.Tensor) -> torch.Tensor:
    """Whether box 1 (centre (..., 2), yaw (...), half extents (..., 2)) overlaps box 2; all
    arguments broadcast against each other. Touching counts as overlap."""
    u1, v1 = box_axes(yaw1)
    u2, v2 = box_axes(yaw2)
    d = c2 - c1
    sep = torch.zeros(torch.broadcast_shapes(d.shape[:-1], yaw1.shape, yaw2.shape), dtype=torch.bool, device=d.device)
    for axis in (u1, v1, u2, v2):
        r1 = h1[..., 0] * (u1 * axis).sum(-1).abs() + h1[..., 1] * (v1 * axis).sum(-1).abs()
        r2 = h2[..., 0] * (u2 * axis).sum(-1).abs() + h2[..., 1] * (v2 * axis).sum(-1).abs()
        sep = sep | ((d * axis).sum(-1).abs() > r1 + r2)
    return ~sep
