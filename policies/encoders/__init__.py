"""Per-modality encoders: RGB -> ViT, depth -> DenseNet, LiDAR -> PointNet++, radar -> RadarNet."""
from __future__ import annotations

import torch.nn as nn

from policies.configs import ENCODER_FOR, DenseNetConfig, PointNet2Config, RadarNetConfig, ViTConfig
from policies.encoders.densenet import DenseNetEncoder
from policies.encoders.pointnet2 import PointNet2Encoder
from policies.encoders.radarnet import RadarNetEncoder
from policies.encoders.vit import ViTEncoder

ENCODER_CLASSES: dict[str, type[nn.Module]] = {
    "rgb": ViTEncoder, "depth": DenseNetEncoder, "lidar": PointNet2Encoder, "radar": RadarNetEncoder}
EXPECTED_CONFIG = {"rgb": ViTConfig, "depth": DenseNetConfig, "lidar": PointNet2Config, "radar": RadarNetConfig}


def build_encoder(modality: str, cfg: ViTConfig | DenseNetConfig | PointNet2Config | RadarNetConfig) -> nn.Module:
    """The encoder for ``modality`` built from its config."""
    if modality not in ENCODER_CLASSES:
        raise ValueError(f"modality: unknown {modality!r}; known: {sorted(ENCODER_CLASSES)}")
    cls = ENCODER_CLASSES[modality]
    expected = EXPECTED_CONFIG[modality]
    if not isinstance(cfg, expected):
        raise ValueError(f"{ENCODER_FOR[modality]}: expected {expected.__name__}, got {type(cfg).__name__}")
    return cls(cfg)


__all__ = ["ENCODER_CLASSES", "build_encoder", "ViTEncoder", "DenseNetEncoder", "PointNet2Encoder",
           "RadarNetEncoder"]
