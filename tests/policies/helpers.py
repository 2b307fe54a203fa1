"""Tiny encoder configs that train in seconds on two CPU cores."""
from __future__ import annotations

from policies.configs import DenseNetConfig, PointNet2Config, SALevel, ViTConfig


def tiny_vit(**kw) -> ViTConfig:
    base = dict(image_size=32, patch_size=8, embed_dim=64, depth=2, num_heads=2, mlp_ratio=2.0,
                dropout=0.0, activation="gelu", out_dim=64)
    return ViTConfig(**{**base, **kw})


def tiny_densenet(**kw) -> DenseNetConfig:
    base = dict(image_size=32, max_depth=30.0, stem_channels=16, stem_kernel=3, stem_stride=2,
                stem_pool=False, growth_rate=12, block_layers=(2, 2, 2), bn_size=2, out_dim=64)
    return DenseNetConfig(**{**base, **kw})


def tiny_pointnet2(**kw) -> PointNet2Config:
    base = dict(num_points=256, levels=(SALevel(32, 0.3, 16, (32, 32, 64)), SALevel(8, 0.6, 8, (64, 64, 128))),
                global_mlp=(128,), head=(), dropout=0.0, out_dim=64)
    return PointNet2Config(**{**base, **kw})
