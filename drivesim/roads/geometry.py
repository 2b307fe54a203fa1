"""Planar geometry helpers (torch unless noted): angle wrapping, yaw quaternions, polyline
resampling, and the oriented-box overlap test.

Vehicles are kinematic, and PhysX reports no kinematic–kinematic contacts, so collisions
(ego vs NPCs, ego vs static obstacles) are decided geometrically on footprints
(:func:`obb_overlap`).
"""
from __future__ import annotations

import math

import numpy as np
import torch

from scenes.polyline import arc_length


def wrap_angle(a: torch.Tensor) -> torch.Tensor:
    """Angles wrapped to [-pi, pi)."""
    return torch.remainder(a + math.pi, 2 * math.pi) - math.pi


def angle_difference(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """The signed angle from ``b`` to ``a``, in (-pi, pi], through atan2 (no remainder of a
    large sum, so as exact as sin / cos of the difference)."""
    d = a - b
    return torch.atan2(torch.sin(d), torch.cos(d))


def yaw_to_quat(yaw: torch.Tensor) -> torch.Tensor:
    """(B,) yaw → (B, 4) wxyz quaternion about +z."""
    half = 0.5 * yaw
    zero = torch.zeros_like(half)
    return torch.stack([torch.cos(half), zero, zero, torch.sin(half)], dim=-1)


def resample_polyline(points: np.ndarray, spacing: float) -> np.ndarray:
    """Points every ``spacing`` metres of arc length along a (M, 2) polyline, from its start
    (numpy; the last point is the last multiple of ``spacing``, not the end)."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(pts) < 2:
        return pts.copy()
    s = arc_length(pts)
    targets = np.arange(0.0, s[-1] + 1e-9, spacing)
    return np.stack([np.interp(targets, s, pts[:, 0]), np.interp(targets, s, pts[:, 1])], axis=1)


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
