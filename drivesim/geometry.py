"""Batched 2-D oriented-box overlap (separating-axis test) in torch.

Vehicles are kinematic, and PhysX reports no kinematic–kinematic contacts, so collisions
(ego vs NPCs, ego vs static obstacles) are decided geometrically on footprints.
"""
from __future__ import annotations

import torch


def obb_overlap(c1: torch.Tensor, yaw1: torch.Tensor, h1: torch.Tensor,
                c2: torch.Tensor, yaw2: torch.Tensor, h2: torch.Tensor) -> torch.Tensor:
    """Whether box 1 (centre (..., 2), yaw (...), half extents (..., 2)) overlaps box 2; all
    arguments broadcast against each other. Touching counts as overlap."""
    # Separating-axis test written in box 1's frame: with the relative yaw's |cos| and |sin|
    # the four axes need no dot products (this runs every step against every obstacle).
    c, s = torch.cos(yaw1), torch.sin(yaw1)
    d = c2 - c1
    dx = c * d[..., 0] + s * d[..., 1]   # centre offset along box 1's axes
    dy = c * d[..., 1] - s * d[..., 0]
    rel = yaw2 - yaw1
    rc, rs = torch.cos(rel), torch.sin(rel)
    ac, as_ = rc.abs(), rs.abs()
    a1, b1, a2, b2 = h1[..., 0], h1[..., 1], h2[..., 0], h2[..., 1]
    sep = dx.abs() > a1 + a2 * ac + b2 * as_                          # box 1's x axis
    sep |= dy.abs() > b1 + a2 * as_ + b2 * ac                          # box 1's y axis
    sep |= (dx * rc + dy * rs).abs() > a2 + a1 * ac + b1 * as_         # box 2's x axis
    sep |= (dy * rc - dx * rs).abs() > b2 + a1 * as_ + b1 * ac         # box 2's y axis
    return ~sep
