"""The sensor interface and the registry of sensor types.

A sensor type is one :class:`Sensor` subclass registered under its observation key with
:func:`register_sensor`; its ``Config`` dataclass is what ``sensors={"<key>": {...}}``
holds. The :class:`~drivesim.sensors.rig.SensorRig` creates the enabled sensors in
registration order, which is also the order of the observation dict.

A step's frame is rendered in two waves, because SAPIEN reads a picture back with a copy on
its one Vulkan queue, behind every render submitted before it: the cameras of sensors with
``renders_first = True`` (the LiDAR ring) are submitted as soon as the poses are set; once
their pictures are in, the other cameras are submitted and the first wave's sensors are read
while those render.
"""
from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import TYPE_CHECKING, Any, ClassVar, Mapping, Sequence

import gymnasium as gym
import sapien
import torch

if TYPE_CHECKING:
    from mani_skill.sensors.camera import CameraConfig

    from drivesim.sensors.suite import SensorSuiteConfig

Pictures = Mapping[str, Mapping[str, torch.Tensor]]
"""raw pictures of one frame: camera uid -> texture name -> (B, H, W, C) tensor"""


class Sensor(ABC):
    """One observation key: its cameras (if any), its space and how it reads a frame.

    Subclasses set ``Config`` (a dataclass with an ``enabled`` field) and implement
    :meth:`space` and :meth:`read`; camera sensors also :meth:`camera_configs` and
    :meth:`reads_cameras` (a sensor without cameras, like ``state``, keeps the defaults)."""

    Config: ClassVar[type]
    renders_first: ClassVar[bool] = False
    name: str

    def __init__(self, cfg: Any, suite: "SensorSuiteConfig", device: torch.device):
        self.cfg, self.suite, self.device = cfg, suite, device

    def camera_configs(self, mount: Any) -> list["CameraConfig"]:
        """ManiSkill camera configs this sensor adds, mounted on ``mount`` (the ego)."""
        return []

    def reads_cameras(self) -> Sequence[str]:
        """Uids of the cameras whose pictures :meth:`read` needs (none by default)."""
        return []

    @abstractmethod
    def space(self) -> gym.Space:
        """The single-env observation space."""

    def during_render(self, env: Any, generator: torch.Generator | None) -> None:
        """Work that needs no pictures, done while a step's frame renders (random draws, the
        state vector); ``generator`` is the rig's noise stream, reseeded by ``reset(seed)``."""

    @abstractmethod
    def read(self, pictures: Pictures, env: Any, generator: torch.Generator | None) -> torch.Tensor:
        """This step's observation (B, ...) from its cameras' pictures."""


SENSOR_TYPES: dict[str, type[Sensor]] = {}


def register_sensor(name: str):
    """Class decorator: register a :class:`Sensor` subclass under observation key ``name``."""

    def deco(cls: type[Sensor]) -> type[Sensor]:
        if name in SENSOR_TYPES and SENSOR_TYPES[name] is not cls:
            raise ValueError(f"sensor type {name!r} is already registered ({SENSOR_TYPES[name].__name__})")
        cls.name = name
        SENSOR_TYPES[name] = cls
        return cls

    return deco


def mount_pose(xyz: Sequence[float], rpy_deg: Sequence[float] = (0.0, 0.0, 0.0)) -> sapien.Pose:
    """A SAPIEN pose in the ego frame from a position and (roll, pitch, yaw) in degrees."""
    pose = sapien.Pose(p=list(xyz))
    pose.set_rpy([math.radians(a) for a in rpy_deg])
    return pose
