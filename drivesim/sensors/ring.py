"""Geometry of the LiDAR's camera ring (pure math and torch; no config import, so that the
config's validation can use it without an import cycle).

The ring: ``K`` pinhole cameras at the LiDAR origin, camera ``k`` yawed by ``k·360°/K``, each
with an off-centre principal point so its frustum covers exactly the elevations the beams
need in its sector, plus a small pixel margin.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import torch

if TYPE_CHECKING:  # annotations only
    from drivesim.sensors.config import LidarConfig

# Pixels kept between the outermost beam and the image border, so that every beam has
# its whole 4x4 planarity stencil inside the image.
_MARGIN_PX = 2.0


def channel_elevations_deg(cfg: LidarConfig) -> torch.Tensor:
    """Channel elevations in degrees, from ``upper_fov_deg`` down to ``lower_fov_deg``."""
    if cfg.channels == 1:
        return torch.tensor([cfg.upper_fov_deg], dtype=torch.float64)
    return torch.linspace(cfg.upper_fov_deg, cfg.lower_fov_deg, cfg.channels, dtype=torch.float64)


def ring_vertical_tangents(upper_deg: float, lower_deg: float, num_cameras: int) -> tuple[float, float]:
    """(top, bottom) tangents a ring camera must cover: a beam at elevation e and azimuth a
    off the optical axis projects to tan(e)/cos(a), largest at the sector edge for e > 0
    and at the centre for e < 0 (and mirrored below)."""
    half = math.pi / num_cameras
    tu, tl = math.tan(math.radians(upper_deg)), math.tan(math.radians(lower_deg))
    top = tu / math.cos(half) if tu > 0 else tu
    bottom = -tl / math.cos(half) if tl < 0 else -tl
    return top, bottom


@dataclass(frozen=True)
class RingCameraGeometry:
    """Intrinsics shared by all ring cameras and each camera's yaw (radians)."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    yaws: tuple[float, ...]

    def intrinsic(self) -> torch.Tensor:
        """3x3 OpenCV intrinsic matrix (pixel centres at +0.5, as SAPIEN)."""
        return torch.tensor([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]],
                            dtype=torch.float64)


def ring_geometry(cfg: LidarConfig) -> RingCameraGeometry:
    """Ring camera intrinsics that cover the beams of ``cfg`` with a small pixel margin."""
    k = cfg.ring_cameras
    w, h = cfg.ring_width, cfg.ring_height
    top, bottom = ring_vertical_tangents(cfg.upper_fov_deg, cfg.lower_fov_deg, k)
    half_t = math.tan(math.pi / k)
    fx = (w / 2.0 - _MARGIN_PX) / half_t
    span = top + bottom
    # A single flat channel (span 0) still needs a finite focal length: give it +-1 deg.
    fy = (h - 2 * _MARGIN_PX) / span if span > 1e-6 else (h / 2.0 - _MARGIN_PX) / math.tan(math.radians(1.0))
    cy = _MARGIN_PX + top * fy if span > 1e-6 else h / 2.0 + top * fy
    yaws = tuple(2.0 * math.pi * i / k for i in range(k))
    return RingCameraGeometry(width=w, height=h, fx=fx, fy=fy, cx=w / 2.0, cy=cy, yaws=yaws)
