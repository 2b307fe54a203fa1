"""ManiSkill shader configs for drivesim's cameras, keeping depth in float metres.

ManiSkill 3.0.1's ``minimal`` pack writes positions as int16 millimetres (saturating at
32.767 m) and its ``default`` pack's texture transform casts them to int16 as well. The
two packs here (GLSL in ``shaders/``, loaded by SAPIEN from their directory) write a
float32 ``Position`` texture instead:

* ``rgbd``: ManiSkill's ``minimal`` pack (lit colour, no shadows) with its int16
  ``PositionSegmentation`` output replaced by float ``Position``; used by the forward
  camera, so one render gives both RGB and metric depth.
* ``depth``: a position-only pass (no lighting, no colour, no composite pass) for the
  LiDAR ring cameras.

The texture transforms keep the float data as is; callers read ``Position[..., 2]``
(OpenGL camera frame: depth = -z) and ``Position[..., 3]`` (1 = surface hit, 0 = none).
"""
from __future__ import annotations

from pathlib import Path

import sapien
import torch
from mani_skill.render.shaders import ShaderConfig

SHADER_ROOT = Path(__file__).resolve().parent / "shaders"


def _color_to_uint8(data: torch.Tensor) -> dict[str, torch.Tensor]:
    rgb = data[..., :3]
    if rgb.dtype != torch.uint8:  # float formats appear if another pack changed the global format
        rgb = (rgb.clamp(0, 1) * 255).round().to(torch.uint8)
    return {"rgb": rgb}


def _position_float(data: torch.Tensor) -> dict[str, torch.Tensor]:
    return {"position": data, "depth": -data[..., 2:3]}


def rgbd_shader_config() -> ShaderConfig:
    """Lit RGB + float32 position (forward camera)."""
    return ShaderConfig(
        shader_pack=str(SHADER_ROOT / "rgbd"),
        texture_names={"Color": ["rgb"], "Position": ["position", "depth"]},
        texture_transforms={"Color": _color_to_uint8, "Position": _position_float},
    )


def depth_shader_config() -> ShaderConfig:
    """Float32 position only (LiDAR ring, stand-alone depth camera)."""
    return ShaderConfig(
        shader_pack=str(SHADER_ROOT / "depth"),
        texture_names={"Position": ["position", "depth"]},
        texture_transforms={"Position": _position_float},
    )


class camera_setup_scope:
    """Context for creating drivesim cameras: pins the picture formats our packs read and,
    on exit, restores SAPIEN's process-wide camera shader dir and formats to what they were
    / SAPIEN's defaults, because ManiSkill leaves the last camera's pack (e.g. ``minimal``)
    active and so breaks unrelated bare-SAPIEN cameras created later in the process.
    SAPIEN fixes a camera's shaders and formats when the camera is created."""

    def __enter__(self) -> "camera_setup_scope":
        self._shader_dir = sapien.render.get_camera_shader_dir()
        set_picture_formats()
        return self

    def __exit__(self, *exc: object) -> None:
        sapien.render.set_camera_shader_dir(self._shader_dir)
        for name in ("Color", "ColorRaw", "Position", "PositionSegmentation"):
            sapien.render.set_picture_format(name, "r32g32b32a32sfloat")


def set_picture_formats() -> None:
    """Pin the global SAPIEN picture formats our packs read. SAPIEN keeps them per process
    and ManiSkill's ``default`` pack switches ``Color`` to float32; uint8 colour is a 4x
    smaller read-back and float32 position keeps metres beyond 32 m."""
    sapien.render.set_picture_format("Color", "r8g8b8a8unorm")
    sapien.render.set_picture_format("ColorRaw", "r8g8b8a8unorm")
    sapien.render.set_picture_format("Position", "r32g32b32a32sfloat")
