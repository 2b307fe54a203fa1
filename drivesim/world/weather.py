"""Time of day and weather (``world.weather``): the sun and ambient light of the scene, the
sky's tint, fog and rain in the colour cameras, and the LiDAR's range and drop-off.

Off by default, which keeps the fixed daylight of the ``-v0`` tasks. When on, every episode
gets a state (fixed, or drawn from the episode's seed with ``randomize``):

- the sun's elevation follows the hour, 70° at noon and below the horizon before 6 h and after
  18 h; its colour warms and dims towards the horizon, the ambient light falls to a night level;
- fog (``fog_visibility_m``, the distance at which contrast falls to 5 %) blends each pixel
  towards the sky's horizon colour by ``1 - exp(-3 d / V)`` from the camera's own depth
  (Koschmieder's law), and cuts the LiDAR's range to V; depth images are not fogged;
- rain (0–1) darkens the lit surfaces (wet asphalt), greys the sky and dims the sun, and drops
  up to 30 % more LiDAR beams;
- at night (daylight under a quarter) the cars' headlights are on (:mod:`drivesim.world.headlights`).

With ``shadows`` the sun casts shadows in the colour cameras (also in the fixed daylight of
``enabled: false``): a 2048² shadow map over a square of ``2 × shadow_extent_m`` centred on the
ego, which follows it every step (so nothing beyond ``shadow_extent_m`` is shadowed). Depth,
LiDAR and the semantic camera see geometry, not light, and are unaffected. Shadows cost one more
pass over the town's triangles per frame (measured by ``drivesim-bench render``).

Colour randomisation is :mod:`drivesim.world.colours`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import torch

from scenes.configtools import require

DAY_SUN = np.array([1.6, 1.55, 1.45])
DAY_AMBIENT = np.array([0.42, 0.42, 0.45])
NIGHT_AMBIENT = np.array([0.03, 0.03, 0.06])
NIGHT_SKY = np.array([0.05, 0.06, 0.12])
HORIZON = np.array([0.78, 0.86, 0.95])  # the sky shader's horizon colour
NOON_ELEVATION_DEG = 70.0
RAIN_DROPOFF = 0.3  # extra LiDAR drop-off at rain 1
HEADLIGHTS_BELOW_DAYLIGHT = 0.25  # night, for the headlights (drivesim.world.headlights)
MAX_SPOT_LIGHTS = 10  # SceneBuffer.spotLights in SAPIEN's (and drivesim's) gbuffer shaders; one is the ego's
SHADOW_MAP_SIZE = 2048
SHADOW_DEPTH_M = 150.0  # the shadow box's reach towards and away from the sun (buildings, hills)
#: what ``randomize`` draws from: the hours, and the fog and rain of the episodes that have them.
#: The hours keep the sun above the horizon: before 6 h and after 18 h daylight is 0 and every
#: hour renders the same dark, so a drawn 20 h would show training data the held-out night.
RANDOM_HOURS = (7.0, 17.0)
RANDOM_FOG_M = (30.0, 300.0)
RANDOM_RAIN = (0.2, 1.0)
RANDOM_FOG_SHARE = RANDOM_RAIN_SHARE = 0.3


@dataclass
class WeatherConfig:
    """``world.weather``: ``time_of_day_h`` (0–24), ``fog_visibility_m`` (0 = clear air),
    ``rain`` (0–1); ``randomize`` draws all three per episode from its seed (hour 7–17, fog in
    30 % of episodes at 30–300 m, rain in 30 % at 0.2–1). ``shadows``: the sun casts shadows
    within ``shadow_extent_m`` of the ego (with or without ``enabled``). ``npc_beams``: how many
    of the NPC cars nearest the ego light the road at night (each a spot light every pixel pays
    for, by day too: ``drivesim-bench render`` measures it)."""

    #: what acts with or without ``enabled`` (configtools does not refuse it while weather is off)
    ACTIVE_WHEN_OFF: ClassVar[tuple[str, ...]] = ("shadows", "shadow_extent_m")

    enabled: bool = False
    time_of_day_h: float = 12.0
    fog_visibility_m: float = 0.0
    rain: float = 0.0
    randomize: bool = False
    shadows: bool = False
    shadow_extent_m: float = 40.0
    npc_beams: int = 2

    def validate(self, prefix: str) -> None:
        require(0.0 <= self.time_of_day_h <= 24.0, f"{prefix}.time_of_day_h",
                f"must be in [0, 24], got {self.time_of_day_h}")
        require(self.fog_visibility_m == 0.0 or self.fog_visibility_m >= 5.0, f"{prefix}.fog_visibility_m",
                f"must be 0 (clear) or >= 5 m, got {self.fog_visibility_m}")
        require(0.0 <= self.rain <= 1.0, f"{prefix}.rain", f"must be in [0, 1], got {self.rain}")
        require(0 <= self.npc_beams < MAX_SPOT_LIGHTS, f"{prefix}.npc_beams",
                f"must be in [0, {MAX_SPOT_LIGHTS - 1}], got {self.npc_beams}")
        require(5.0 <= self.shadow_extent_m <= 500.0, f"{prefix}.shadow_extent_m",
                f"must be in [5, 500] m, got {self.shadow_extent_m}")


@dataclass
class WeatherState:
    """One episode's weather: sun elevation (rad), fog visibility (m, inf = clear), rain."""

    time_of_day_h: float
    fog_visibility_m: float
    rain: float

    @classmethod
    def from_dict(cls, d: dict) -> "WeatherState":
        """From :meth:`as_dict`'s form (``fog_visibility_m`` 0 = clear air)."""
        fog = float(d["fog_visibility_m"])
        return cls(float(d["time_of_day_h"]), fog if fog > 0 else math.inf, float(d["rain"]))

    def as_dict(self) -> dict[str, float]:
        """The config's form (clear air as fog 0), as shards and suites record a weather."""
        fog = 0.0 if math.isinf(self.fog_visibility_m) else round(self.fog_visibility_m, 2)
        return {"time_of_day_h": round(self.time_of_day_h, 3), "fog_visibility_m": fog, "rain": round(self.rain, 3)}

    @property
    def sun_elevation(self) -> float:
        return math.radians(NOON_ELEVATION_DEG) * math.sin(math.pi * (self.time_of_day_h - 6.0) / 12.0)

    @property
    def daylight(self) -> float:
        """0 at night, 1 with the sun at its noon height."""
        return float(np.clip(math.sin(self.sun_elevation) / math.sin(math.radians(NOON_ELEVATION_DEG)), 0.0, 1.0))

    def sun(self) -> tuple[list[float], list[float]]:
        """Direction the sunlight travels (world frame, z up) and its colour."""
        e = max(self.sun_elevation, math.radians(2.0))  # below the horizon: a faint light from just above it
        azimuth = math.pi * (self.time_of_day_h - 6.0) / 12.0  # rises in the east (+x), sets in the west
        towards_sun = np.array([math.cos(e) * math.cos(azimuth), math.cos(e) * math.sin(azimuth), math.sin(e)])
        k = self.daylight
        warm = np.array([1.0, 0.8 + 0.2 * k, 0.6 + 0.4 * k])
        colour = DAY_SUN * k * warm * (1.0 - 0.4 * self.rain)
        return (-towards_sun).tolist(), colour.tolist()

    def ambient(self) -> list[float]:
        k = math.sqrt(self.daylight)
        return (NIGHT_AMBIENT + (DAY_AMBIENT - NIGHT_AMBIENT) * k * (1.0 - 0.3 * self.rain)).tolist()

    def sky_tint(self) -> np.ndarray:
        """Per-channel factor on the sky shader's daylight colours."""
        k = math.sqrt(self.daylight)
        dusk = 4.0 * k * (1.0 - k)  # strongest half way between night and day
        tint = NIGHT_SKY + (1.0 - NIGHT_SKY) * k + dusk * np.array([0.25, 0.0, -0.25])
        grey = tint.mean()
        return np.clip(tint + (grey * 0.8 - tint) * self.rain, 0.0, 1.5)


def draw_state(cfg: WeatherConfig, rng: np.random.Generator) -> WeatherState:
    """The episode's weather: ``cfg``'s values, or drawn from ``rng`` with ``randomize``."""
    if not cfg.randomize:
        fog = cfg.fog_visibility_m if cfg.fog_visibility_m > 0 else math.inf
        return WeatherState(cfg.time_of_day_h, fog, cfg.rain)
    hour = float(rng.uniform(*RANDOM_HOURS))
    fog = float(rng.uniform(*RANDOM_FOG_M)) if rng.random() < RANDOM_FOG_SHARE else math.inf
    rain = float(rng.uniform(*RANDOM_RAIN)) if rng.random() < RANDOM_RAIN_SHARE else 0.0
    return WeatherState(hour, fog, rain)


def randomize_can_draw(state: WeatherState) -> bool:
    """Whether ``randomize`` can draw ``state`` (to within its ranges' closure)."""
    fog_ok = math.isinf(state.fog_visibility_m) or RANDOM_FOG_M[0] <= state.fog_visibility_m <= RANDOM_FOG_M[1]
    rain_ok = state.rain == 0.0 or RANDOM_RAIN[0] <= state.rain <= RANDOM_RAIN[1]
    return RANDOM_HOURS[0] <= state.time_of_day_h <= RANDOM_HOURS[1] and fog_ok and rain_ok


def _sun_entities(sub: Any) -> list:
    return [(e, c) for e in sub.entities for c in e.components if type(c).__name__ == "RenderDirectionalLightComponent"]


def apply_lighting(scene: Any, state: WeatherState) -> None:
    """Set the ambient light and every directional light (the sun) of ``scene`` to ``state``."""
    import sapien

    direction, colour = state.sun()
    rotation = _light_pose(direction).q
    scene.set_ambient_light(state.ambient())
    for sub in scene.sub_scenes:
        sub.ambient_light = state.ambient()
        for entity, comp in _sun_entities(sub):
            comp.color = colour
            entity.set_pose(sapien.Pose(entity.pose.p, rotation))  # the position is the shadow box's centre


def sun_entities(scene: Any) -> list[list]:
    """Per sub-scene, the entities holding its directional lights (looked up once, moved often)."""
    return [[e for e, _ in _sun_entities(sub)] for sub in scene.sub_scenes]


def follow_sun(suns: list[list], xy: torch.Tensor) -> None:
    """Centre each sub-scene's shadow box on its ego, ``xy`` (num_envs, 2); ``suns`` from
    :func:`sun_entities`. A directional light's position only places its shadow map, its light
    falls everywhere the same."""
    import sapien

    points = xy.detach().cpu().tolist()
    for k, entities in enumerate(suns):
        x, y = points[min(k, len(points) - 1)]
        for entity in entities:
            entity.set_pose(sapien.Pose([x, y, 0.0], entity.pose.q))


def _light_pose(direction: list[float]) -> Any:
    """SAPIEN shines a directional light along its entity's +x axis (as ManiSkill places it)."""
    import sapien

    return sapien.Pose([0, 0, 0], sapien.math.shortest_rotation([1, 0, 0], direction))


def apply_to_colour(rgb: torch.Tensor, depth: torch.Tensor, state: WeatherState, sky_depth: float) -> torch.Tensor:
    """A colour camera's picture (B, H, W, 3) uint8 under ``state``, from the same camera's depth
    (B, H, W) in metres (``sky_depth`` or more where nothing was drawn)."""
    img = rgb.float()
    sky = (depth >= sky_depth)[..., None]
    tint = torch.as_tensor(state.sky_tint(), dtype=img.dtype, device=img.device)
    img = torch.where(sky, img * tint, img * (1.0 - 0.25 * state.rain))
    if math.isfinite(state.fog_visibility_m):
        fog_colour = torch.as_tensor(HORIZON * state.sky_tint() * 255.0, dtype=img.dtype, device=img.device)
        transmit = torch.exp(-3.0 * depth.clamp_max(1e4) / state.fog_visibility_m)[..., None]
        transmit = torch.where(sky, torch.zeros_like(transmit), transmit)
        img = img * transmit + fog_colour * (1.0 - transmit)
    return img.clamp(0, 255).round().to(torch.uint8)
