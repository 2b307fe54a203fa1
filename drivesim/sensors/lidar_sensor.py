"""The ``lidar`` sensor: a ring of inverse-depth cameras sampled by :class:`LidarSampler`; with
``intensity`` or ``labels`` the ring also writes each pixel's actor, and a point takes the class
of its beam's nearest pixel."""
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
from drivesim.sensors.semantic import CLASS_ID, CLASSES, ClassTable
from drivesim.sensors.shader_packs import ring_labels_shader_config, ring_shader_config
from drivesim.sensors.textures import INVERSE_DEPTH_MAP, SEGMENTATION
from drivesim.world.weather import RAIN_DROPOFF

#: reflectance per class id (:data:`CLASSES`): retro-reflective paint and car bodies bright,
#: asphalt and vegetation dull; nothing drawn reflects nothing
REFLECTANCE = {"unlabeled": 0.3, "road": 0.15, "lane_marking": 0.8, "sidewalk": 0.3, "building": 0.4,
               "vegetation": 0.35, "pole": 0.6, "vehicle": 0.7, "pedestrian": 0.3, "traffic_light": 0.6,
               "sky": 0.0, "ground": 0.25}
ATTENUATION_PER_M = 0.004  # CARLA's default atmosphere attenuation rate: intensity x exp(-0.004 x range)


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
        self._labelled = cfg.intensity or cfg.labels
        self.class_table = ClassTable(device)
        self._reflectance = torch.tensor([REFLECTANCE[c] for c in CLASSES], device=device)

    def camera_configs(self, mount: Any) -> list[CameraConfig]:
        g, cfg = self.sampler.geometry, self.cfg
        intrinsic = g.intrinsic().numpy()
        return [CameraConfig(uid, mount_pose(cfg.mount_xyz, (0, 0, math.degrees(yaw))), g.width, g.height,
                             intrinsic=intrinsic, near=0.05, far=cfg.range_m * 1.5, mount=mount,
                             shader_config=ring_labels_shader_config() if self._labelled else ring_shader_config())
                for uid, yaw in zip(self._uids, g.yaws)]

    def reads_cameras(self) -> Sequence[str]:
        return self._uids

    def space(self) -> gym.Space:
        return gym.spaces.Box(-np.inf, np.inf, (self.cfg.num_points, len(self.cfg.point_columns())), np.float32)

    def during_render(self, env: Any, generator: torch.Generator | None) -> None:
        weather = getattr(env, "weather_state", None)
        extra = RAIN_DROPOFF * weather.rain if weather is not None else 0.0
        self._draws = self.sampler.draw(env.num_envs, generator, extra)

    def read(self, pictures: Pictures, env: Any, generator: torch.Generator | None) -> torch.Tensor:
        g = self.sampler.geometry  # (H, W) pictures on the CPU, (B, H, W, 1) from ManiSkill's GPU path
        ring = torch.stack([pictures[uid][INVERSE_DEPTH_MAP].reshape(-1, g.height, g.width)
                            for uid in self._uids], 1)
        draws, self._draws = self._draws, None  # drawn while a step's frame rendered; None after a reset
        weather = getattr(env, "weather_state", None)
        foggy = weather is not None and math.isfinite(weather.fog_visibility_m)
        fog_range = weather.fog_visibility_m if foggy else None
        out = self.sampler(ring.to(self.device), generator, draws, fog_range)
        if not self._labelled:
            return out.points
        actors = torch.stack([pictures[uid][SEGMENTATION][..., 1].reshape(-1, g.height, g.width)
                              for uid in self._uids], 1)
        beam_actor = self.sampler.nearest_pixel_values(actors.to(torch.int64).to(self.device))
        label = self.class_table.classes(env.scene, beam_actor.gather(1, out.beams)).long()
        returned = (out.num_returns > 0)[:, None]
        label = torch.where(returned, label, torch.full_like(label, CLASS_ID["unlabeled"]))
        columns = [out.points]
        if self.cfg.intensity:
            distance = (out.points - self.sampler.origin).norm(dim=-1)
            intensity = self._reflectance[label] * torch.exp(-ATTENUATION_PER_M * distance)
            columns.append(torch.where(returned, intensity, torch.zeros_like(intensity))[..., None])
        if self.cfg.labels:
            columns.append(label.float()[..., None])
        return torch.cat(columns, -1)
