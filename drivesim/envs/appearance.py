"""How the world looks this episode: ``world.weather`` (sun, sky, fog, rain, the ego's
headlights, the NPCs' lamps) and ``world.randomize_colours``, drawn at each reset."""
from __future__ import annotations

from typing import Any

import numpy as np

from drivesim.world.colours import randomize_colours
from drivesim.world.headlights import add_headlights, paint_headlamps, set_headlights
from drivesim.world.vehicle import VehicleConfig
from drivesim.world.weather import WeatherState, apply_lighting, draw_state

HEADLIGHT_HEIGHT_M = 0.7


class WorldAppearance:
    """Builds the ego's headlights (with weather on) and redraws the look per episode."""

    def __init__(self, world_cfg: Any):
        self.cfg = world_cfg
        self.headlights: list = []

    def build(self, ego: Any, vehicle_cfg: VehicleConfig) -> None:
        if self.cfg.weather.enabled:
            self.headlights = add_headlights(ego, vehicle_cfg.length - vehicle_cfg.rear_overhang, HEADLIGHT_HEIGHT_M)

    def reset(self, scene: Any, seed: int, salt: int = 0) -> WeatherState | None:
        """One draw per reset (the scene is shared by its envs) from ``seed`` and the world's
        ``salt`` (its town: so seed 0 of two towns has two weathers), weather and colours each
        from their own stream; returns the weather (None when it is off)."""
        state = None
        if self.cfg.weather.enabled:
            state = draw_state(self.cfg.weather, np.random.default_rng([seed, 0x57, salt]))
            apply_lighting(scene, state)
            set_headlights(self.headlights, state)
            paint_headlamps(scene, state)
        if self.cfg.randomize_colours:
            randomize_colours(scene, np.random.default_rng([seed, 0xC0, salt]))
        return state
