"""PointNet++ LiDAR encoder (paper 3.1.3): set-abstraction levels, a global level, an MLP.

The sampling and grouping of every level (farthest point sampling, ball query) depend on the
point coordinates only, never on the weights. :meth:`PointNet2Encoder.geometry` computes them
once per cloud as a packed index row; a replay stores that row beside the cloud (group
:data:`GEOMETRY_KEY`) so that an update, which encodes each stored cloud many times, skips
them: the encoder output is the same either way.
"""
from __future__ import annotations

from typing import Any, Sequence

import torch
import torch.nn as nn

from policies.configs import PointNet2Config, SALevel
from policies.encoders.inputs import as_tensor, prepare_points
from policies.encoders.point_ops import ball_query, farthest_point_sample, gather_points

#: the observation group holding :meth:`PointNet2Encoder.geometry` of the ``lidar`` group
GEOMETRY_KEY = "lidar_geometry"
#: the index dtype of a stored geometry row (enough for clouds of up to 32,767 points)
GEOMETRY_DTYPE = torch.int16


def max_pool(x: torch.Tensor, dim: int) -> torch.Tensor:
    """Max over ``dim``. With a gradient to propagate, ``max`` rather than ``amax``: its backward
    scatters to the one arg-max instead of comparing every element with the maximum (about 2x
    cheaper on the CPU). The gradients agree: ties come from a point repeated in a group
    (ball-query padding) or from ReLU zeros, and the repeated copies' gradients sum on that one
    point either way. Without one (the target encoder), ``amax``: the same values, and it skips
    the arg-max bookkeeping (over 10x cheaper on the CPU)."""
    if x.requires_grad and torch.is_grad_enabled():
        return x.max(dim=dim).values
    return x.amax(dim=dim)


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

    @property
    def index_width(self) -> int:
        """Indices per cloud in a geometry row: S centres and S x K group members."""
        return self.npoint * (1 + self.nsample)

    def sample_and_group(self, xyz: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Centre indices ``(B, S)`` (FPS) and group indices ``(B, S, K)`` (ball query) into ``xyz``."""
        centre_idx = farthest_point_sample(xyz, self.npoint)
        return centre_idx, ball_query(xyz, gather_points(xyz, centre_idx), self.radius, self.nsample)

    def forward(self, xyz: torch.Tensor, feats: torch.Tensor | None,
                index: tuple[torch.Tensor, torch.Tensor] | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """``index``: this level's :meth:`sample_and_group` of ``xyz``, if already known."""
        centre_idx, groups = index if index is not None else self.sample_and_group(xyz)
        centres = gather_points(xyz, centre_idx)  # (B, S, 3)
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
    A cloud of exactly ``num_points`` points is not resampled: its :meth:`geometry` is fixed.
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

    def geometry_width(self, cloud_points: int) -> int | None:
        """Length of a :meth:`geometry` row for clouds of ``cloud_points`` points, or None when
        such clouds are resampled at random (their grouping is not a function of the cloud)."""
        if cloud_points != self.cfg.num_points or cloud_points > torch.iinfo(GEOMETRY_DTYPE).max:
            return None
        return sum(level.index_width for level in self.levels)

    @torch.no_grad()
    def geometry(self, points: Any) -> torch.Tensor:
        """Every level's centre and group indices of clouds ``(B, num_points, 3+)``, packed
        ``(B, geometry_width)`` as :data:`GEOMETRY_DTYPE`; pass it back as ``forward(points,
        geometry=...)`` to skip sampling and grouping."""
        dev = self.head[-1].weight.device
        xyz = as_tensor(points, dev)
        if self.geometry_width(xyz.shape[-2]) is None:
            raise ValueError(f"lidar geometry: clouds of {xyz.shape[-2]} points are resampled to "
                             f"{self.cfg.num_points} at random; their grouping cannot be stored")
        xyz = prepare_points(xyz, self.cfg.num_points, self.cfg.normalize, self.cfg.range_m, None, dev)
        rows = []
        for level in self.levels:
            centre_idx, groups = level.sample_and_group(xyz)
            rows += [centre_idx, groups.flatten(1)]
            xyz = gather_points(xyz, centre_idx)
        return torch.cat(rows, 1).to(GEOMETRY_DTYPE)

    def _unpack(self, geometry: torch.Tensor) -> list[tuple[torch.Tensor, torch.Tensor]]:
        sizes = [size for level in self.levels for size in (level.npoint, level.npoint * level.nsample)]
        if geometry.dim() != 2 or geometry.shape[1] != sum(sizes):
            raise ValueError(f"{GEOMETRY_KEY}: expected (B, {sum(sizes)}), got shape {tuple(geometry.shape)}")
        parts = geometry.long().split(sizes, 1)
        return [(parts[2 * i], parts[2 * i + 1].view(-1, level.npoint, level.nsample))
                for i, level in enumerate(self.levels)]

    def forward(self, points: Any, generator: torch.Generator | None = None,
                geometry: torch.Tensor | None = None) -> torch.Tensor:
        """``geometry``: the clouds' :meth:`geometry` rows (optional; the same output, faster)."""
        dev = self.head[-1].weight.device
        if generator is None and not self.training:
            generator = torch.Generator(device=dev).manual_seed(self.cfg.sample_seed)
        if geometry is not None and self.geometry_width(as_tensor(points).shape[-2]) is None:
            raise ValueError(f"{GEOMETRY_KEY} given for clouds that are resampled at random")
        xyz = prepare_points(points, self.cfg.num_points, self.cfg.normalize, self.cfg.range_m,
                             generator, dev)
        index = self._unpack(geometry.to(dev)) if geometry is not None else [None] * len(self.levels)
        feats = None
        for level, level_index in zip(self.levels, index):
            xyz, feats = level(xyz, feats, level_index)
        # global level: every remaining point is one group around the origin
        g = max_pool(self.global_mlp(torch.cat([xyz, feats], dim=-1)), dim=1)
        return self.head(g)
