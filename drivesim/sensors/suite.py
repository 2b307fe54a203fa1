"""The sensor suite: one validated config per registered sensor type, built from ``sensors={...}``.

A sensor is turned off with ``{"rgb": False}``, ``{"rgb": None}`` or
``{"rgb": {"enabled": False}}``; a disabled sensor creates no camera. Keys are the
registered sensor types (:data:`drivesim.sensors.base.SENSOR_TYPES`), in registration order.
"""
from __future__ import annotations

import dataclasses
from typing import Any, Mapping

# the built-in sensor types register themselves on import
import drivesim.sensors.cameras  # noqa: F401
import drivesim.sensors.lidar_sensor  # noqa: F401
import drivesim.sensors.radar  # noqa: F401
import drivesim.sensors.semantic  # noqa: F401
import drivesim.sensors.state  # noqa: F401
from drivesim.sensors.base import SENSOR_TYPES
from drivesim.sensors.cameras import same_geometry
from scenes.configtools import config_error, from_dict


class SensorSuiteConfig:
    """All sensors of the ego: ``suite.rgb``, ``suite.lidar``, ... (one config per registered
    sensor type). Build with :meth:`from_dict`."""

    def __init__(self, configs: Mapping[str, Any]):
        self.configs = dict(configs)

    def __getattr__(self, name: str) -> Any:
        configs = self.__dict__.get("configs", {})
        if name in configs:
            return configs[name]
        raise AttributeError(f"{type(self).__name__} has no sensor {name!r} (sensors: {', '.join(configs)})")

    def __eq__(self, other: object) -> bool:
        return isinstance(other, SensorSuiteConfig) and self.configs == other.configs

    def to_dict(self) -> dict[str, dict]:
        return {name: dataclasses.asdict(cfg) for name, cfg in self.configs.items()}

    def differences(self, other: "SensorSuiteConfig") -> list[tuple[str, Any, Any]]:
        """``(sensor.key, this value, other's value)`` for every setting where the two differ,
        defaults included, in registration order."""
        mine, theirs = self.to_dict(), other.to_dict()
        return [(f"{name}.{key}", value, theirs[name].get(key)) for name in mine
                for key, value in mine[name].items() if theirs[name].get(key) != value]

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | "SensorSuiteConfig" | None,
                  prefix: str = "sensors") -> "SensorSuiteConfig":
        """``{"rgb": {...} | bool | None, "depth": ..., ...}``; missing sensors take their
        defaults (every sensor but the radar is on by default); ``True`` turns one on with its
        default settings."""
        if isinstance(data, SensorSuiteConfig):
            data = data.to_dict()
        if data is None:
            data = {}
        if not isinstance(data, Mapping):
            raise config_error(prefix, f"expected a dict, got {type(data).__name__} {data!r}")
        unknown = sorted(set(data) - set(SENSOR_TYPES))
        if unknown:
            raise config_error(f"{prefix}.{unknown[0]}", f"unknown sensor (valid: {', '.join(SENSOR_TYPES)})")
        built = {}
        for name, sensor_cls in SENSOR_TYPES.items():
            value = data.get(name, {})
            if value is None or value is False:
                value = {"enabled": False}
            elif value is True:
                value = {"enabled": True}
            built[name] = from_dict(sensor_cls.Config, value, f"{prefix}.{name}")
        return cls(built)

    @property
    def enabled(self) -> tuple[str, ...]:
        """Names of the enabled sensors, in observation order."""
        return tuple(n for n, cfg in self.configs.items() if cfg.enabled)

    @property
    def depth_shares_rgb_camera(self) -> bool:
        """Whether one camera renders both RGB and depth."""
        r, d = self.rgb, self.depth
        return r.enabled and d.enabled and same_geometry(r, d)
