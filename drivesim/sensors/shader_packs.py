"""ManiSkill shader configs for drivesim's cameras, keeping depth in float metres.

ManiSkill 3.0.1's ``minimal`` pack writes positions as int16 millimetres (saturating at
32.767 m) and its ``default`` pack's texture transform casts them to int16 as well. The
packs here (GLSL in ``shaders/``, loaded by SAPIEN from their directory) keep depth in
float32 from the gbuffer on:

* ``rgbd``: ManiSkill's ``minimal`` pack (lit colour, no shadows, analytic sky) whose
  composite pass also writes ``DepthMap``; used by the forward camera, so one render gives
  RGB and metric depth.
* ``depth``: a position-only gbuffer pass (no lighting, no colour) and a ``DepthMap``
  composite; the forward depth camera when its geometry differs from the RGB camera's.
* ``semantic``: a geometry-only gbuffer pass writing ``Segmentation`` (the drawn
  object's ids); the semantic camera maps its actor ids to classes.
* ``ring``: the same geometry-only gbuffer pass writing ``InverseDepthMap`` (r32sfloat,
  1 / depth in 1/m, 0 where nothing was drawn) and nothing else; the LiDAR ring cameras.
  What the LiDAR reads comes straight from the one pass, a 4x smaller read-back than a
  position image. ``ring_labels`` also writes ``Segmentation``, for a LiDAR with intensity or
  labels.

``DepthMap`` (r32sfloat) is metres along the optical axis, ``NO_SURFACE_DEPTH`` where nothing
was drawn (the env clamps it to the far plane: a composite pass has no per-camera uniform);
reading it is a 4x smaller read-back than the position image and needs no per-pixel work.
(SAPIEN takes texture names ending in "Depth" for depth attachments, hence the name.)
The LiDAR's planarity stencil stays in torch (:class:`drivesim.sensors.lidar.LidarSampler`):
as a composite pass it cost lavapipe more than the torch ops do (``drivesim-bench render``).
"""
from __future__ import annotations

from pathlib import Path

import sapien
import torch
from mani_skill.render.shaders import ShaderConfig

from drivesim.sensors.textures import (COLOR, DEPTH_MAP, INVERSE_DEPTH_MAP, PINNED_FORMATS, SAPIEN_FORMATS,
                                       SEGMENTATION)

SHADER_ROOT = Path(__file__).resolve().parent / "shaders"


def _color_to_uint8(data: torch.Tensor) -> dict[str, torch.Tensor]:
    rgb = data[..., :3]
    if rgb.dtype != torch.uint8:  # float formats appear if another pack changed the global format
        rgb = (rgb.clamp(0, 1) * 255).round().to(torch.uint8)
    return {"rgb": rgb}


NO_SURFACE_DEPTH = 3.0e38  # the ``DepthMap`` of pixels without a surface (common/metric_depth.glsl)


def _one_channel(key: str):
    """Texture transform of a one-channel float picture: (B, H, W, 1) under ``key``."""
    return lambda data: {key: data.reshape(*data.shape[:3], 1)}


def rgbd_shader_config() -> ShaderConfig:
    """Lit RGB + float32 metric depth (forward camera)."""
    return ShaderConfig(
        shader_pack=str(SHADER_ROOT / "rgbd"),
        texture_names={COLOR: ["rgb"], DEPTH_MAP: ["depth"]},
        texture_transforms={COLOR: _color_to_uint8, DEPTH_MAP: _one_channel("depth")},
    )


def depth_shader_config() -> ShaderConfig:
    """Float32 metric depth only (stand-alone forward depth camera)."""
    return ShaderConfig(
        shader_pack=str(SHADER_ROOT / "depth"),
        texture_names={DEPTH_MAP: ["depth"]},
        texture_transforms={DEPTH_MAP: _one_channel("depth")},
    )


def ring_shader_config() -> ShaderConfig:
    """Float32 inverse depth only (LiDAR ring cameras)."""
    return ShaderConfig(
        shader_pack=str(SHADER_ROOT / "ring"),
        texture_names={INVERSE_DEPTH_MAP: ["inverse_depth"]},
        texture_transforms={INVERSE_DEPTH_MAP: _one_channel("inverse_depth")},
    )


def _actor_ids(data):
    """Texture transform of ``Segmentation``: the actor per-scene ids, (B, H, W, 1)."""
    return {"segmentation": data[..., 1:2]}


def ring_labels_shader_config() -> ShaderConfig:
    """The ring pack's inverse depth plus each pixel's segmentation ids (a labelled LiDAR)."""
    return ShaderConfig(
        shader_pack=str(SHADER_ROOT / "ring_labels"),
        texture_names={INVERSE_DEPTH_MAP: ["inverse_depth"], SEGMENTATION: ["segmentation"]},
        texture_transforms={INVERSE_DEPTH_MAP: _one_channel("inverse_depth"),
                            SEGMENTATION: _actor_ids},
    )


def semantic_shader_config() -> ShaderConfig:
    """The drawn actor's per-scene id per pixel, 0 where nothing was drawn (semantic camera)."""
    return ShaderConfig(
        shader_pack=str(SHADER_ROOT / "semantic"),
        texture_names={SEGMENTATION: ["segmentation"]},
        texture_transforms={SEGMENTATION: _actor_ids},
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
        for name, fmt in SAPIEN_FORMATS.items():
            sapien.render.set_picture_format(name, fmt)


def set_picture_formats() -> None:
    """Pin the global SAPIEN picture formats our packs read. SAPIEN keeps them per process
    and ManiSkill's ``default`` pack switches ``Color`` to float32; uint8 colour is a 4x
    smaller read-back, float32 position keeps metres beyond 32 m, and one-channel (inverse)
    depth is a 4x smaller read-back than the position image."""
    for name, fmt in PINNED_FORMATS.items():
        sapien.render.set_picture_format(name, fmt)
