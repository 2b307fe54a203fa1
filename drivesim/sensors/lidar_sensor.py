"""The ``lidar`` sensor: a ring of inverse-depth cameras sampled by :class:`LidarSampler`."""
from __future__ import annotations

import math
from typing import Any, Sequence

import gymnasium as gym
import numpy as np
import torch
from mani_skill.sensors.camera import CameraConfig

from drivesim.sensors.base import Pictures, Sensor, mount_pose, register_sensor
from drivesim.sensors.config import LidarConfig
from drivesim.sensors.lidar import LidarDraws, LidarSampler
from drivesim.sensors.shader_packs import ring_shader_config
from drivesim.sensors.textures import INVERSE_DEPTH_MAP


@register_sensor("lidar")
class LidarSensor(Sensor):
    """float32 (B, N, 3) points in the ego frame. Its ring renders in the first wave, so the
    beams are sampled while the forward cameras render; the random numbers of a step's sample
    (drop-off, noise, subsampling) are drawn while the ring renders."""

    Config = LidarConfig
    renders_first = True

    def __init__(self, cfg: LidarConfig, suite: Any, device: torch.device):
        super().__init__(cfg, suite, device)
        self.sampler = LidarSampler(cfg, device)
        self._uids = [f"lidar_{k}" for k in range(cfg.ring_cameras)]
        self._draws: LidarDraws | None = None

    def camera_configs(self, mount: Any) -> list[CameraConfig]:
        g, cfg = self.sampler.geometry, self.cfg
        intrinsic = g.intrinsic().numpy()
        return [CameraConfig(uid, mount_pose(cfg.mount_xyz, (0, 0, math.degrees(yaw))), g.width, g.height,
                             intrinsic=intrinsic, near=0.05, far=cfg.range_m * 1.5, mount=mount,
                             shader_config=ring_shader_config())
                for uid, yaw in zip(self._uids, g.yaws)]

    def reads_cameras(self) -> Sequence[str]:
        return self._uids

    def space(self) -> gym.Space:
        return gym.spaces.Box(-np.inf, np.inf, (self.cfg.num_points, 3), np.float32)

    def during_render(self, env: Any, generator: torch.Generator | None) -> None:
        self._draws = self.sampler.draw(env.num_envs, generator)

    def read(self, pictures: Pictures, env: Any, generator: torch.Generator | None) -> torch.Tensor:
        g = self.sampler.geometry  # (H, W) pictures on the CPU, (B, H, W, 1) from ManiSkill's GPU path
        ring = torch.stack([pictures[uid][INVERSE_DEPTH_MAP].reshape(-1, g.height, g.width)
                            for uid in self._uids], 1)
        draws, self._draws = self._draws, None  # drawn while a step's frame rendered; None after a reset
        return self.sampler(ring.to(self.device), generator, draws).points
