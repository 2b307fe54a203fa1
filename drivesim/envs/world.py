"""The base env's world and bodies: the flat test world, the ego's actors, the chase camera."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping

import sapien

from drivesim.world.pedestrians import PedestrianConfig
from drivesim.world.traffic_lights import TrafficLightConfig
from drivesim.world.vehicle import VehicleConfig
from drivesim.world.weather import WeatherConfig
from scenes.configtools import config_error, from_dict, require


@dataclass
class BoxSpec:
    """A static box: centre and half sizes in metres (world frame), yaw in degrees, RGB(A) colour."""

    center: tuple[float, float, float]
    half_size: tuple[float, float, float]
    yaw_deg: float = 0.0
    color: tuple[float, ...] = (0.6, 0.6, 0.6)

    def validate(self, prefix: str) -> None:
        require(all(h > 0 for h in self.half_size), f"{prefix}.half_size",
                f"must be > 0, got {self.half_size}")
        require(len(self.color) in (3, 4), f"{prefix}.color", "must have 3 or 4 values")


@dataclass
class WorldConfig:
    """The base env's world: a flat ground square (12 triangles) plus optional boxes (the town
    tasks build their town instead); ``weather`` (time of day, fog, rain) applies to every task."""

    ground: bool = True
    ground_half_extent: float = 250.0
    ground_color: tuple[float, float, float] = (0.35, 0.35, 0.35)
    boxes: tuple[dict, ...] = ()
    weather: WeatherConfig = field(default_factory=WeatherConfig)  # time of day and weather (drivesim.world.weather)
    randomize_colours: bool = False  # repaint buildings and cars every reset (drivesim.world.colours)
    traffic_lights: TrafficLightConfig = field(default_factory=TrafficLightConfig)  # town tasks (drivesim.world.traffic_lights)
    pedestrians: PedestrianConfig = field(default_factory=PedestrianConfig)  # town tasks (drivesim.world.pedestrians)
    box_specs: tuple[BoxSpec, ...] = field(default=(), init=False)

    def validate(self, prefix: str) -> None:
        self.weather.validate(f"{prefix}.weather")
        self.traffic_lights.validate(f"{prefix}.traffic_lights")
        self.pedestrians.validate(f"{prefix}.pedestrians")
        require(self.ground_half_extent > 0, f"{prefix}.ground_half_extent",
                f"must be > 0, got {self.ground_half_extent}")
        specs = []
        for i, box in enumerate(self.boxes):
            if not isinstance(box, Mapping):
                raise config_error(f"{prefix}.boxes[{i}]", f"expected a dict, got {box!r}")
            for key in ("center", "half_size"):
                if key not in box:
                    raise config_error(f"{prefix}.boxes[{i}].{key}", "missing")
            specs.append(from_dict(BoxSpec, box, f"{prefix}.boxes[{i}]"))
        self.box_specs = tuple(specs)


@dataclass
class ChaseCameraConfig:
    """The ``render_mode="rgb_array"`` camera behind the car (ego frame mount)."""

    width: int = 512
    height: int = 384
    fov_deg: float = 60.0
    mount_xyz: tuple[float, float, float] = (-6.0, 0.0, 3.0)
    mount_rpy_deg: tuple[float, float, float] = (0.0, 12.0, 0.0)

    def validate(self, prefix: str) -> None:
        require(self.width > 0, f"{prefix}.width", f"must be > 0, got {self.width}")
        require(self.height > 0, f"{prefix}.height", f"must be > 0, got {self.height}")
        require(0.0 < self.fov_deg < 180.0, f"{prefix}.fov_deg", f"must be in (0, 180), got {self.fov_deg}")


def build_flat_world(scene: Any, cfg: WorldConfig) -> None:
    """A flat ground (a 12-triangle box top at z = 0) plus ``cfg.boxes``, all static."""
    if cfg.ground:
        b = scene.create_actor_builder()
        e = cfg.ground_half_extent
        b.add_box_visual(half_size=[e, e, 0.05], material=sapien.render.RenderMaterial(
            base_color=[*cfg.ground_color, 1.0], roughness=0.9))
        b.initial_pose = sapien.Pose(p=[0, 0, -0.05])
        b.build_static(name="ground")
    for i, box in enumerate(cfg.box_specs):
        b = scene.create_actor_builder()
        color = list(box.color) + [1.0] * (4 - len(box.color))
        b.add_box_visual(half_size=list(box.half_size), material=sapien.render.RenderMaterial(base_color=color))
        b.add_box_collision(half_size=list(box.half_size))
        pose = sapien.Pose(p=list(box.center))
        pose.set_rpy([0.0, 0.0, math.radians(box.yaw_deg)])
        b.initial_pose = pose
        b.build_static(name=f"box_{i}")


def build_ego(scene: Any, v: VehicleConfig) -> tuple[Any, Any]:
    """The ego's two kinematic actors: (sensor mount with a collision box and no visual, visible
    body). The body is a separate visual-only actor so that it can be hidden from the sensors:
    ManiSkill only hides actors without collision shapes, and on the GPU hiding moves the actor
    away, which must not move the mounted cameras."""
    centre = [v.length / 2 - v.rear_overhang, 0.0, v.height / 2]
    half = [v.length / 2, v.width / 2, v.height / 2]
    b = scene.create_actor_builder()
    b.add_box_collision(pose=sapien.Pose(p=centre), half_size=half)
    b.initial_pose = sapien.Pose()
    mount = b.build_kinematic(name="ego")
    b = scene.create_actor_builder()
    lower = (0.2 * v.height, 0.65 * v.height)  # wheels' clearance up to the belt line
    b.add_box_visual(pose=sapien.Pose(p=[centre[0], 0.0, sum(lower) / 2]),
                     half_size=[v.length / 2, v.width / 2, (lower[1] - lower[0]) / 2],
                     material=sapien.render.RenderMaterial(base_color=[0.1, 0.3, 0.8, 1.0]))
    b.add_box_visual(pose=sapien.Pose(p=[centre[0] - 0.1 * v.length, 0.0, (lower[1] + v.height) / 2]),
                     half_size=[v.length * 0.25, v.width * 0.45, (v.height - lower[1]) / 2],
                     material=sapien.render.RenderMaterial(base_color=[0.15, 0.15, 0.2, 1.0]))
    b.initial_pose = sapien.Pose()
    return mount, b.build_kinematic(name="ego_body")
