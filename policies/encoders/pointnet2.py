"""PointNet++ LiDAR encoder (paper 3.1.3): set-abstraction levels, a global level, an MLP."""
from __future__ import annotations

from typing import Any, Sequence

import torch
import torch.nn as nn

from policies.configs import PointNet2Config, SALevel
from policies.encoders.inputs import prepare_points
from policies.encoders.point_ops import ball_query, farthest_point_sample, gather_points


def max_pool(x: torch.Tensor, dim: int) -> torch.Tensor:
    """Max over ``dim``. ``max`` rather than ``amax``: its backward scatters to the one arg-max
    instead of comparing every element with the maximum (about 2x cheaper on the CPU). The
    gradients agree: ties come from a point repeated in a group (ball-query padding) or from
    ReLU zeros, and the repeated copies' gradients sum on that one point either way."""
    return x.max(dim=dim).values


class SharedMLP(nn.Module):
    """Per-point Linear-BN-ReLU layers on the last axis of ``(..., C)``."""

    def __init__(self, c_in: int, widths: Sequence[int]) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        for w in widths:
            layers += [nn.Linear(c_in, w, bias=False), nn.BatchNorm1d(w), nn.ReLU(inplace=True)]
            c_in = w
        self.net = nn.Sequential(*layers)
        self.out_dim = c_in

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        shape = x.shape[:-1]
        return self.net(x.reshape(-1, x.shape[-1])).view(*shape, self.out_dim)


class SetAbstraction(nn.Module):
    """FPS centroids -> ball-query groups (relative xyz + features) -> shared MLP -> max pool."""

    def __init__(self, level: SALevel, c_in: int) -> None:
        super().__init__()
        self.npoint, self.radius, self.nsample = level.npoint, level.radius, level.nsample
        self.mlp = SharedMLP(c_in + 3, level.mlp)
        self.out_dim = self.mlp.out_dim

    def forward(self, xyz: torch.Tensor, feats: torch.Tensor | None) -> tuple[torch.Tensor, torch.Tensor]:
        centres = gather_points(xyz, farthest_point_sample(xyz, self.npoint))  # (B, S, 3)
        groups = ball_query(xyz, centres, self.radius, self.nsample)  # (B, S, K)
        # coordinates relative to the centroid and divided by the radius: each level sees local
        # shape at a comparable scale
        local = (gather_points(xyz, groups) - centres.unsqueeze(2)) / self.radius
        if feats is not None:
            local = torch.cat([local, gather_points(feats, groups)], dim=-1)
        return centres, max_pool(self.mlp(local), dim=2)


class PointNet2Encoder(nn.Module):
    """LiDAR batch ``(B, N, 3+)`` (any N) -> feature ``(B, out_dim)``.

    In training mode the resampling to ``num_points`` is random; in eval mode it uses a
    generator seeded with ``cfg.sample_seed`` on every call, so evaluation is deterministic.
    """

    modality = "lidar"
    name = "pointnet2"

    def __init__(self, cfg: PointNet2Config) -> None:
        super().__init__()
        cfg.validate()
        self.cfg = cfg
        self.out_dim = cfg.out_dim
        levels, c = [], 0
        for lv in cfg.levels:
            levels.append(SetAbstraction(lv, c))
            c = levels[-1].out_dim
        self.levels = nn.ModuleList(levels)
        self.global_mlp = SharedMLP(c + 3, cfg.global_mlp)
        head: list[nn.Module] = []
        c = self.global_mlp.out_dim
        for w in cfg.head:
            # LayerNorm, not BatchNorm: the head sees one row per cloud, and an RL policy is
            # run on batches of one in training mode
            head += [nn.Linear(c, w), nn.LayerNorm(w), nn.ReLU(inplace=True), nn.Dropout(cfg.dropout)]
            c = w
        head.append(nn.Linear(c, cfg.out_dim))
        self.head = nn.Sequential(*head)
        for m in self.modules():  # Kaiming initialisation (paper Table 3)
            if isinstance(m, nn.Linear):
                nn.init.kaiming_normal_(m.weight, nonlinearity="relu")

    def forward(self, points: Any, generator: torch.Generator | None = None) -> torch.Tensor:
        dev = self.head[-1].weight.device
        if generator is None and not self.training:
            generator = torch.Generator(device=dev).manual_seed(self.cfg.sample_seed)
        xyz = prepare_points(points, self.cfg.num_points, self.cfg.normalize, self.cfg.range_m,
                             generator, dev)
        feats = None
        for level in self.levels:
            xyz, feats = level(xyz, feats)
        # global level: every remaining point is one group around the origin
        g = max_pool(self.global_mlp(torch.cat([xyz, feats], dim=-1)), dim=1)
        return self.head(g)
