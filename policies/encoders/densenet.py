"""DenseNet depth encoder (paper 3.1.2): conv stem, dense blocks + transitions, pool, FC."""
from __future__ import annotations

from typing import Any

import torch
import torch.nn as nn

from policies.configs import DenseNetConfig
from policies.encoders.inputs import prepare_depth


class DenseLayer(nn.Module):
    """BN-ReLU-1x1 conv (bottleneck) - BN-ReLU-3x3 conv; output concatenated to the input."""

    def __init__(self, c_in: int, growth: int, bn_size: int) -> None:
        super().__init__()
        mid = bn_size * growth
        self.body = nn.Sequential(
            nn.BatchNorm2d(c_in), nn.ReLU(inplace=True), nn.Conv2d(c_in, mid, 1, bias=False),
            nn.BatchNorm2d(mid), nn.ReLU(inplace=True), nn.Conv2d(mid, growth, 3, padding=1, bias=False))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.cat([x, self.body(x)], dim=1)


def dense_block(c_in: int, layers: int, growth: int, bn_size: int) -> tuple[nn.Sequential, int]:
    """``layers`` dense layers; every layer sees all earlier outputs (feature reuse)."""
    mods = [DenseLayer(c_in + i * growth, growth, bn_size) for i in range(layers)]
    return nn.Sequential(*mods), c_in + layers * growth


def transition(c_in: int, c_out: int) -> nn.Sequential:
    """BN-ReLU-1x1 conv then 2x2 average pool: halves resolution between dense blocks."""
    return nn.Sequential(nn.BatchNorm2d(c_in), nn.ReLU(inplace=True), nn.Conv2d(c_in, c_out, 1, bias=False),
                         nn.AvgPool2d(2))


class DenseNetEncoder(nn.Module):
    """Depth batch in metres (any layout :func:`prepare_depth` accepts) -> ``(B, out_dim)``."""

    modality = "depth"
    name = "densenet"

    def __init__(self, cfg: DenseNetConfig) -> None:
        super().__init__()
        cfg.validate()
        self.cfg = cfg
        self.out_dim = cfg.out_dim
        stem: list[nn.Module] = [
            nn.Conv2d(cfg.in_channels, cfg.stem_channels, cfg.stem_kernel, stride=cfg.stem_stride,
                      padding=cfg.stem_kernel // 2, bias=False),
            nn.BatchNorm2d(cfg.stem_channels), nn.ReLU(inplace=True)]
        if cfg.stem_pool:
            stem.append(nn.MaxPool2d(3, stride=2, padding=1))
        body: list[nn.Module] = []
        c = cfg.stem_channels
        for i, layers in enumerate(cfg.block_layers):
            block, c = dense_block(c, layers, cfg.growth_rate, cfg.bn_size)
            body.append(block)
            if i < len(cfg.block_layers) - 1:
                c_next = max(1, int(c * cfg.compression))
                body.append(transition(c, c_next))
                c = c_next
        self.stem = nn.Sequential(*stem)
        self.body = nn.Sequential(*body, nn.BatchNorm2d(c), nn.ReLU(inplace=True))
        self.pool = nn.AdaptiveAvgPool2d(1)
        self.fc = nn.Linear(c, cfg.out_dim)
        self.feature_channels = c
        for m in self.modules():  # Kaiming initialisation, as the paper uses (Table 2-3)
            if isinstance(m, nn.Conv2d):
                nn.init.kaiming_normal_(m.weight, nonlinearity="relu")

    def forward(self, depth: Any) -> torch.Tensor:
        x = prepare_depth(depth, self.cfg.image_size, self.cfg.max_depth, self.fc.weight.device,
                          self.cfg.in_channels)
        if self.cfg.frame_difference:
            change = (x[:, :1] - x[:, 1:]) * (self.cfg.max_depth / self.cfg.difference_scale_m)
            x = torch.cat([x[:, :1], change.clamp(-1.0, 1.0)], dim=1)
        x = self.body(self.stem(x))
        return self.fc(torch.flatten(self.pool(x), 1))
