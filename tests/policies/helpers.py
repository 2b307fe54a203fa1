"""Tiny encoder configs that train in seconds on two CPU cores, and synthetic BC episodes."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from drivesim.dataset import write_episode
from policies.configs import DenseNetConfig, PointNet2Config, SALevel, ViTConfig
from policies.pretrain.driving_model import AUX_LABELS
from tests.rl.helpers import TINY_FUSION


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


#: the BC model's policy section with the tiny fusion encoders (a few seconds of updates on the CPU)
TINY_BC_POLICY = {"fusion": "cpu", "fusion_overrides": TINY_FUSION, "latent_dim": 16, "actor_hidden_dims": [32],
                  "critic_hidden_dims": [32]}

COMMAND_LAYOUT = ["speed", "steering", "acceleration", "command_follow", "command_left", "command_straight",
                  "command_right", "junction_distance"]


def synthetic_episode(rng: np.random.Generator, steps: int) -> dict:
    """Frames whose steering is readable from the image (brightness of the left half) and whose
    lateral error from the depth: a task the fusion model can learn in a few hundred updates."""
    b = rng.random(steps).astype(np.float32)
    rgb = np.zeros((steps, 32, 32, 3), np.uint8)
    rgb[:, :, :16] = (b * 255).astype(np.uint8)[:, None, None, None]
    depth = np.repeat(rng.uniform(2, 20, steps).astype(np.float16)[:, None, None], 32, 1).repeat(32, 2)
    lidar = rng.normal(0, 5, (steps, 128, 3)).astype(np.float16)
    state = np.zeros((steps, 8), np.float32)
    state[:, 3] = 1.0
    labels = {k: rng.normal(0, 1, steps).astype(np.float32) for k in AUX_LABELS}
    labels["lateral_error"] = (depth[:, 0, 0].astype(np.float32) - 11.0) / 9.0
    labels.update(speed=np.zeros(steps, np.float32), command=np.zeros(steps, np.int64))
    action = np.stack([2 * b - 1, np.full(steps, 0.3, np.float32)], 1)
    arrays = {"action": action, "applied_action": action, "noisy": np.zeros(steps, bool),
              "reward": np.zeros(steps, np.float32)}
    return {"obs": {"rgb": rgb, "depth": depth, "lidar": lidar, "state": state}, "arrays": arrays, "labels": labels}


def synthetic_folder(root: Path, episodes: list[tuple[str, int]], steps: int = 8,
                     extra_labels: tuple[str, ...] = ()) -> Path:
    """A Navigate dataset folder of synthetic episodes, one per ``(town, seed)``, with its
    ``dataset.yaml``; ``extra_labels`` are added as random labels."""
    (root / "episodes").mkdir(parents=True)
    rng = np.random.default_rng(0)
    for town, seed in episodes:
        ep = synthetic_episode(rng, steps)
        ep["labels"].update({k: rng.normal(0, 1, steps).astype(np.float32) for k in extra_labels})
        meta = {"task": "DriveSim-Navigate-v0", "town": town, "start": "random", "seed": seed, "steps": steps,
                "state_layout": COMMAND_LAYOUT}
        write_episode(root / "episodes" / f"{town.replace(':', '_')}_seed{seed}.h5", ep["obs"], ep["arrays"],
                      ep["labels"], meta)
    sensors = {"rgb": {"width": 32, "height": 32}, "depth": {"width": 32, "height": 32}, "lidar": {"num_points": 128},
               "state": {"route": "command"}}
    (root / "dataset.yaml").write_text(yaml.safe_dump({"sensors": sensors}))
    return root
