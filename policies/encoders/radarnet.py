"""Radar encoder: a PointNet over the radar's detections (shared MLP, masked max and mean pool)."""
from __future__ import annotations

import torch
import torch.nn as nn

from policies.configs import RadarNetConfig


class RadarNetEncoder(nn.Module):
    """Detections ``(B, N, 4)`` (range m, azimuth rad, altitude rad, radial velocity m/s; all-zero
    rows are no detection, as ``drivesim``'s radar writes them) -> ``(B, out_dim)``.

    Each detection gets the same MLP on (range, lateral offset, height, radial velocity, azimuth,
    altitude), the first four divided by their scales (:class:`RadarNetConfig`); the detections
    are pooled by a max and a mean over the valid rows, so the feature does not depend on their
    order or count. Without any detection the pools are 0."""

    modality = "radar"
    name = "radarnet"

    def __init__(self, cfg: RadarNetConfig) -> None:
        super().__init__()
        cfg.validate()
        self.cfg = cfg
        self.out_dim = cfg.out_dim
        layers: list[nn.Module] = []
        c = 6
        for width in cfg.point_mlp:
            layers += [nn.Linear(c, width), nn.ReLU(inplace=True)]
            c = width
        self.point_mlp = nn.Sequential(*layers)
        self.fc = nn.Linear(2 * c, cfg.out_dim)
        scale = torch.tensor([cfg.range_scale, cfg.lateral_scale, cfg.height_scale, cfg.velocity_scale, 1.0, 1.0])
        self.register_buffer("scale", 1.0 / scale, persistent=False)

    def forward(self, detections: torch.Tensor) -> torch.Tensor:
        x = detections.to(self.fc.weight.device, torch.float32)
        x = torch.nan_to_num(x, nan=0.0, posinf=0.0, neginf=0.0)
        rng, az, alt, vel = x.unbind(-1)
        valid = (rng > 0)[..., None]  # (B, N, 1)
        lateral, height = rng * alt.cos() * az.sin(), rng * alt.sin()
        h = self.point_mlp(torch.stack([rng, lateral, height, vel, az, alt], -1) * self.scale)
        count = valid.sum(1).clamp_min(1)
        pooled_max = torch.where(valid, h, torch.zeros_like(h)).amax(1)  # ReLU features are >= 0
        pooled_mean = (h * valid).sum(1) / count
        return self.fc(torch.cat([pooled_max, pooled_mean], -1))
