"""The colour and depth cameras: ``rgb`` (lit colour) and ``depth`` (metric depth) ahead, one
camera when they share their geometry, and ``cameras``, extra colour views each under its own
observation key."""
from __future__ import annotations

import math
from typing import Any, Sequence

import gymnasium as gym
import numpy as np
import torch
from mani_skill.sensors.camera import CameraConfig

from drivesim.sensors.base import Pictures, Sensor, mount_pose, register_sensor
from drivesim.sensors.config import CameraGeometry, DepthConfig, NamedCamerasConfig, RGBConfig
from drivesim.sensors.history import FrameHistory
from drivesim.sensors.shader_packs import NO_SURFACE_DEPTH, depth_shader_config, rgbd_shader_config
from drivesim.sensors.textures import COLOR, DEPTH_MAP
from drivesim.world.weather import apply_to_colour

FRONT, FRONT_DEPTH = "front", "front_depth"  # camera uids


def weathered_colour(pictures: Pictures, uid: str, env: Any, device: torch.device) -> torch.Tensor:
    """Camera ``uid``'s colour (B, H, W, 3) uint8, under the episode's weather when it has one
    (fog from the same camera's depth: the ``rgbd`` pack writes both)."""
    rgb = pictures[uid][COLOR][..., :3].to(device)
    state = getattr(env, "weather_state", None)
    if state is None:
        return rgb
    depth = pictures[uid][DEPTH_MAP].to(device).reshape(rgb.shape[:3])
    return apply_to_colour(rgb, depth, state, NO_SURFACE_DEPTH / 2)


def same_geometry(a: CameraGeometry, b: CameraGeometry) -> bool:
    """Whether two cameras see the same pixels (resolution, fov, clip planes, mount)."""
    keys = ("width", "height", "fov_deg", "near", "far", "mount_xyz", "mount_rpy_deg")
    return all(getattr(a, k) == getattr(b, k) for k in keys)


def forward_camera(uid: str, g: CameraGeometry, mount: Any, shader_config) -> CameraConfig:
    """A ManiSkill camera config of geometry ``g`` on ``mount`` with ``shader_config``."""
    return CameraConfig(uid, mount_pose(g.mount_xyz, g.mount_rpy_deg), g.width, g.height,
                        fov=math.radians(g.fov_deg), near=g.near, far=g.far, mount=mount,
                        shader_config=shader_config)


@register_sensor("rgb")
class RGBSensor(Sensor):
    """uint8 (B, H, W, 3) from the ``rgbd`` pack's camera ``front`` (which also writes depth)."""

    Config = RGBConfig

    def camera_configs(self, mount: Any) -> list[CameraConfig]:
        return [forward_camera(FRONT, self.cfg, mount, rgbd_shader_config())]

    def reads_cameras(self) -> Sequence[str]:
        return [FRONT]

    def space(self) -> gym.Space:
        return gym.spaces.Box(0, 255, (self.cfg.height, self.cfg.width, 3), np.uint8)

    def read(self, pictures: Pictures, env: Any, generator: torch.Generator | None) -> torch.Tensor:
        return weathered_colour(pictures, FRONT, env, self.device)


@register_sensor("depth")
class DepthSensor(Sensor):
    """float32 (B, H, W) metres along the optical axis, clamped to ``far``; with ``stack`` > 1,
    (B, stack, H, W), newest frame first, and with ``channel_axis`` (B, 1, H, W). Read from the RGB
    camera when the geometries agree (no
    extra rendering), else from its own ``depth``-pack camera."""

    Config = DepthConfig

    def __init__(self, cfg: DepthConfig, suite: Any, device: torch.device):
        super().__init__(cfg, suite, device)
        self._camera_uid = FRONT if suite.depth_shares_rgb_camera else FRONT_DEPTH
        self._history = FrameHistory(cfg.stack, cfg.stack_stride) if cfg.stack > 1 else None

    def camera_configs(self, mount: Any) -> list[CameraConfig]:
        if self._camera_uid == FRONT:
            return []
        return [forward_camera(FRONT_DEPTH, self.cfg, mount, depth_shader_config())]

    def reads_cameras(self) -> Sequence[str]:
        return [self._camera_uid]

    def space(self) -> gym.Space:
        frames = (self.cfg.stack,) if self.cfg.stack > 1 or self.cfg.channel_axis else ()
        return gym.spaces.Box(0.0, np.inf, (*frames, self.cfg.height, self.cfg.width), np.float32)

    def read(self, pictures: Pictures, env: Any, generator: torch.Generator | None) -> torch.Tensor:
        # metres from the shader; pixels without a surface read the far plane
        depth = pictures[self._camera_uid][DEPTH_MAP].to(self.device)
        depth = depth.reshape(depth.shape[0], self.cfg.height, self.cfg.width).clamp_max(self.cfg.far)
        if self._history is not None:
            return self._history.push(depth, env.elapsed_steps)
        return depth.unsqueeze(1) if self.cfg.channel_axis else depth


@register_sensor("cameras")
class NamedCamerasSensor(Sensor):
    """uint8 (B, H, W, 3) colour per named view (``sensors.cameras.views``), each under its own
    observation key; the views render with the RGB camera's pack (lit colour, same sky)."""

    Config = NamedCamerasConfig

    def __init__(self, cfg: NamedCamerasConfig, suite: Any, device: torch.device):
        super().__init__(cfg, suite, device)
        self.views = cfg.geometries()

    @staticmethod
    def uid(name: str) -> str:
        return f"view_{name}"

    def camera_configs(self, mount: Any) -> list[CameraConfig]:
        return [forward_camera(self.uid(name), g, mount, rgbd_shader_config()) for name, g in self.views.items()]

    def reads_cameras(self) -> Sequence[str]:
        return [self.uid(name) for name in self.views]

    def space(self) -> gym.spaces.Dict:
        return gym.spaces.Dict({name: gym.spaces.Box(0, 255, (g.height, g.width, 3), np.uint8)
                                for name, g in self.views.items()})

    def read(self, pictures: Pictures, env: Any, generator: torch.Generator | None) -> dict[str, torch.Tensor]:
        return {name: weathered_colour(pictures, self.uid(name), env, self.device) for name in self.views}
