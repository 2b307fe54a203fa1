"""Offline rendering of a town with a plain SAPIEN scene (no ManiSkill env): a posed camera that
returns RGB, metric depth and per-pixel material labels. Used by `drivesim-render` and the
rendering tests and benchmark."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sapien
from transforms3d.euler import euler2quat

from drivesim.town_builder import build_town, composite_sky, setup_lighting
from scenes import Town


@dataclass
class Frame:
    rgb: np.ndarray  # (H, W, 3) uint8, sky composited
    depth: np.ndarray  # (H, W) float32 metres along the optical axis; inf where nothing was hit
    labels: np.ndarray  # (H, W) int32 index into `names`; -1 where nothing was hit (sky)
    names: list[str]


def render_device() -> sapien.Device:
    """The device ManiSkill renders on: CUDA when there is one, else SAPIEN's CPU device (lavapipe).
    SAPIEN holds one renderer per process, so offline scenes must use the same one as the envs."""
    try:
        return sapien.Device("cuda")
    except RuntimeError:
        return sapien.Device("cpu")


def camera_pose(xy, yaw: float, height: float, pitch: float = 0.0) -> sapien.Pose:
    """SAPIEN cameras look along their +x with +z up; ``pitch`` > 0 looks down."""
    return sapien.Pose([float(xy[0]), float(xy[1]), float(height)], euler2quat(0.0, pitch, yaw, "sxyz"))


class OfflineRenderer:
    """A SAPIEN scene holding one town (or just a ground plane) and one camera."""

    def __init__(self, town: Town | None, width: int = 320, height: int = 320, fov_deg: float = 90.0,
                 near: float = 0.1, far: float = 300.0, shadows: bool = False):
        self.scene = sapien.Scene([sapien.physx.PhysxCpuSystem(), sapien.render.RenderSystem(render_device())])
        setup_lighting(self.scene, shadows=shadows)
        if town is not None:
            self.actors = build_town(self.scene, town)
        else:
            # A near-empty reference scene: one 2-triangle ground quad.
            b = self.scene.create_actor_builder()
            b.add_box_visual(half_size=[400, 400, 0.01], material=[0.36, 0.42, 0.30])
            b.set_initial_pose(sapien.Pose([0, 0, -0.04]))
            self.actors = [b.build_static(name="ground")]
        self.names = [a.name for a in self.actors]
        self._label_of_id = {a.per_scene_id: i for i, a in enumerate(self.actors)}
        self.camera = self.scene.add_camera("forward", int(width), int(height), np.deg2rad(fov_deg), near, far)

    def render(self, xy, yaw: float, height: float = 1.6, pitch: float = 0.0, labels: bool = True) -> Frame:
        self.camera.set_entity_pose(camera_pose(xy, yaw, height, pitch))
        self.scene.update_render()
        self.camera.take_picture()
        colour = self.camera.get_picture("Color")
        position = self.camera.get_picture("Position")
        hit = position[..., 2] < 0.0  # background keeps z = 0; real surfaces lie in front (-z)
        depth = np.where(hit, -position[..., 2], np.inf).astype(np.float32)
        rgb = (np.clip(colour[..., :3], 0, 1) * 255 + 0.5).astype(np.uint8)
        rgb = composite_sky(rgb, hit)
        label_map = np.full(hit.shape, -1, dtype=np.int32)
        if labels:
            seg = self.camera.get_picture("Segmentation")[..., 1]  # per-entity id
            lut = np.full(int(seg.max()) + 1, -1, dtype=np.int32)
            for entity_id, k in self._label_of_id.items():
                if entity_id < len(lut):
                    lut[entity_id] = k
            label_map = np.where(hit, lut[seg], -1)
        return Frame(rgb=rgb, depth=depth, labels=label_map, names=self.names)
