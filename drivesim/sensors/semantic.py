"""The ``semantic`` sensor: per-pixel class ids from a forward camera.

A geometry-only pass (the ``semantic`` shader pack) writes each pixel's actor id; the sensor
maps actor ids to classes by the actors' names, which the town builder and the env give by
kind (``town_road``, ``town_marking_white``, ``npc_3``, ``ego_body``, ...). Pixels where nothing
was drawn are ``sky``. The classes and palette follow CARLA's semantic camera (its CityScapes
colours), with the same meaning for each name; the ids are drivesim's own.
"""
from __future__ import annotations

from typing import Any, Sequence

import gymnasium as gym
import numpy as np
import torch
from mani_skill.sensors.camera import CameraConfig

from drivesim.sensors.base import Pictures, Sensor, register_sensor
from drivesim.sensors.cameras import forward_camera
from drivesim.sensors.config import SemanticConfig
from drivesim.sensors.shader_packs import semantic_shader_config
from drivesim.sensors.textures import SEGMENTATION

SEMANTIC = "front_semantic"  # camera uid

#: class names by id
CLASSES = ("unlabeled", "road", "lane_marking", "sidewalk", "building", "vegetation", "pole", "vehicle",
           "pedestrian", "traffic_light", "sky", "ground")
CLASS_ID = {name: i for i, name in enumerate(CLASSES)}
#: RGB colour of each class id, for pictures (CARLA's CityScapes palette)
PALETTE = np.array([(0, 0, 0), (128, 64, 128), (157, 234, 50), (244, 35, 232), (70, 70, 70), (107, 142, 35),
                    (153, 153, 153), (0, 0, 142), (220, 20, 60), (250, 170, 30), (70, 130, 180), (81, 0, 81)],
                   dtype=np.uint8)
#: actor-name prefixes and their class, the first that matches decides
NAME_CLASSES = (("town_road", "road"), ("town_marking", "lane_marking"), ("town_sidewalk", "sidewalk"),
                ("town_curb", "sidewalk"), ("town_building", "building"), ("town_tree", "vegetation"),
                ("town_pole", "pole"), ("town_car", "vehicle"), ("npc_", "vehicle"), ("ego", "vehicle"),
                ("pedestrian", "pedestrian"), ("traffic_light", "traffic_light"), ("town_ground", "ground"))


def actor_class(name: str) -> int:
    """The class id of an actor by its name (``unlabeled`` when no prefix matches)."""
    for prefix, cls in NAME_CLASSES:
        if name.startswith(prefix):
            return CLASS_ID[cls]
    return CLASS_ID["unlabeled"]


def colourise(class_ids: np.ndarray) -> np.ndarray:
    """(…, H, W) class ids -> (…, H, W, 3) uint8 palette colours."""
    return PALETTE[np.asarray(class_ids, dtype=np.int64).clip(0, len(PALETTE) - 1)]


class ClassTable:
    """The class id of each actor id of a scene (index 0, nothing drawn, is ``sky``), built from
    the actors' names on first use and again when the scene is rebuilt."""

    def __init__(self, device: torch.device):
        self.device = device
        self._table: torch.Tensor | None = None
        self._scene_key: tuple[int, int] | None = None

    def __call__(self, scene: Any) -> torch.Tensor:
        key = (id(scene), len(scene.actors))
        if self._table is None or self._scene_key != key:
            ids = {int(a.per_scene_id.reshape(-1)[0]): actor_class(name) for name, a in scene.actors.items()}
            table = torch.full((max(ids, default=0) + 1,), CLASS_ID["unlabeled"], dtype=torch.uint8)
            for actor_id, cls in ids.items():
                table[actor_id] = cls
            table[0] = CLASS_ID["sky"]
            self._table, self._scene_key = table.to(self.device), key
        return self._table

    def classes(self, scene: Any, actor_ids: torch.Tensor) -> torch.Tensor:
        """uint8 class ids of ``actor_ids`` (any shape; an id past the table, an actor added
        after it was built, reads ``unlabeled`` until the scene's actor count changes)."""
        table = self(scene)
        ids = actor_ids.to(torch.int64).to(self.device)
        return torch.where(ids < len(table), table[ids.clamp_max(len(table) - 1)],
                           torch.full_like(ids, CLASS_ID["unlabeled"], dtype=torch.uint8))


@register_sensor("semantic")
class SemanticSensor(Sensor):
    """uint8 (B, H, W) class ids (:data:`CLASSES`) from its own ``semantic``-pack camera."""

    Config = SemanticConfig

    def __init__(self, cfg: SemanticConfig, suite: Any, device: torch.device):
        super().__init__(cfg, suite, device)
        self.class_table = ClassTable(device)

    def camera_configs(self, mount: Any) -> list[CameraConfig]:
        return [forward_camera(SEMANTIC, self.cfg, mount, semantic_shader_config())]

    def reads_cameras(self) -> Sequence[str]:
        return [SEMANTIC]

    def space(self) -> gym.Space:
        return gym.spaces.Box(0, len(CLASSES) - 1, (self.cfg.height, self.cfg.width), np.uint8)

    def read(self, pictures: Pictures, env: Any, generator: torch.Generator | None) -> torch.Tensor:
        ids = pictures[SEMANTIC][SEGMENTATION][..., 1].reshape(-1, self.cfg.height, self.cfg.width)
        return self.class_table.classes(env.scene, ids)
