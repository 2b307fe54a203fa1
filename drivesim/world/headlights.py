"""Headlights at night (daylight under `drivesim.world.weather.HEADLIGHTS_BELOW_DAYLIGHT`).

- The ego: one spot light ahead of its bumper, aimed slightly down, mounted on the car.
- The NPC cars: two emissive front lamps each (seen by the cameras in the dark), and a light
  beam for the ``world.weather.npc_beams`` cars nearest the ego within :data:`BEAM_RANGE_M`: a
  pool of spot lights moved onto those cars before every frame. A pool, not a light per car,
  because SAPIEN's shaders hold at most `drivesim.world.weather.MAX_SPOT_LIGHTS` spot lights per scene
  and every light costs each pixel; a car further away lights the road too faintly to be seen
  past the ego's own beam. No light casts a shadow (each would be a pass over the whole town).
By day every beam is black and the lamps are unlit grey.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np
import sapien
import torch

from drivesim.maniskill_adapter import actor_entities
from drivesim.world.weather import HEADLIGHTS_BELOW_DAYLIGHT, MAX_SPOT_LIGHTS, WeatherState
from scenes.scenery import CAR_HALF

HEADLIGHT = [60.0, 56.0, 48.0]  # spot light emission (warm white)
BEAM_RANGE_M = 80.0
LAMP_HEIGHT_M = 0.8
BEAM_PITCH = -0.06  # aimed slightly down: the pool falls 10 m or so ahead
OFF = [0.0, 0.0, 0.0]


def is_night(state: WeatherState) -> bool:
    """Whether the headlights are on in ``state``."""
    return state.daylight < HEADLIGHTS_BELOW_DAYLIGHT


def _spot() -> Any:
    spot = sapien.render.RenderSpotLightComponent()
    spot.shadow = False  # SAPIEN's default casts one
    spot.color = OFF
    spot.inner_fov, spot.outer_fov = math.radians(40.0), math.radians(80.0)
    return spot


def add_headlights(ego: Any, front_m: float, height_m: float) -> list:
    """A spot light on each sub-scene's ego entity, ``front_m`` ahead of the rear axle, off until
    :func:`set_headlights`; returns the light components."""
    lights = []
    for entity in actor_entities(ego):
        spot = _spot()
        spot.set_local_pose(sapien.Pose([front_m, 0.0, height_m], sapien.math.shortest_rotation([1, 0, 0],
                                                                                              [1, 0, BEAM_PITCH])))
        entity.add_component(spot)
        lights.append(spot)
    return lights


def set_headlights(lights: list, state: WeatherState) -> None:
    """The ego's headlights on at night, else off."""
    for spot in lights:
        spot.color = HEADLIGHT if is_night(state) else OFF


def paint_headlamps(scene: Any, state: WeatherState) -> None:
    """The NPC cars' front lamps (`drivesim.town_builder.build_npc_car`): lit warm white at night
    (emissive, so the cameras see them in the dark), unlit grey by day."""
    night = is_night(state)
    colour, emission = ([1.0, 0.95, 0.8, 1.0], [1.0, 0.95, 0.8, 2.0]) if night else ([0.7, 0.7, 0.65, 1.0], [0.0] * 4)
    for name, actor in scene.actors.items():
        if not name.startswith("npc_"):
            continue
        for entity in actor_entities(actor):
            shapes = [s for c in entity.components for s in getattr(c, "render_shapes", ())]
            for shape in shapes[2:]:
                for part in shape.parts:
                    part.material.base_color, part.material.emission = colour, emission


class NpcBeams:
    """The pool of NPC headlight beams: ``count`` spot lights per sub-scene, each put on one of the
    nearest active NPC cars ahead of their bonnet and aimed along their heading."""

    def __init__(self, count: int, range_m: float = BEAM_RANGE_M):
        if not 0 <= count < MAX_SPOT_LIGHTS:  # one is the ego's
            raise ValueError(f"NPC beams: at most {MAX_SPOT_LIGHTS - 1}, got {count}")
        self.count, self.range_m = count, range_m
        self.beams: list[list[tuple[Any, Any]]] = []  # per sub-scene: (entity, spot light)
        self.lit: list[list[int]] = []  # per sub-scene: the NPC index each beam is on (-1 off)

    def build(self, scene: Any) -> None:
        for sub in scene.sub_scenes:
            beams = []
            for k in range(self.count):
                entity = sapien.Entity()
                entity.name = f"npc_beam_{k}"
                spot = _spot()
                entity.add_component(spot)
                sub.add_entity(entity)
                beams.append((entity, spot))
            self.beams.append(beams)
            self.lit.append([-1] * self.count)

    def show(self, night: bool, ego_xy: torch.Tensor, npc_xy: torch.Tensor, npc_yaw: torch.Tensor,
             active: torch.Tensor) -> None:
        """Put the beams on the nearest active NPCs of each env (ego ``(B, 2)``, NPCs ``(B, N, 2)``,
        ``(B, N)``, ``(B, N)``) at night; all off by day."""
        if not self.count or (not night and all(j == -1 for lit in self.lit for j in lit)):
            return  # by day, once every beam is off, there is nothing to move
        dist = torch.linalg.norm(npc_xy - ego_xy[:, None, :], dim=-1)
        dist = torch.where(active & night, dist, torch.full_like(dist, math.inf))
        k = min(self.count, dist.shape[1])
        near_d, near_i = dist.topk(k, dim=1, largest=False) if k else (dist[:, :0], dist[:, :0].long())
        near_d, near_i = near_d.cpu().numpy(), near_i.cpu().numpy()
        xy, yaw = npc_xy.cpu().numpy(), npc_yaw.cpu().numpy()
        for b, beams in enumerate(self.beams):
            env = min(b, len(near_i) - 1)
            for j, (entity, spot) in enumerate(beams):
                if j >= k or not near_d[env, j] <= self.range_m:
                    if self.lit[b][j] != -1:
                        spot.color, self.lit[b][j] = OFF, -1
                    continue
                n = int(near_i[env, j])
                c, s = math.cos(yaw[env, n]), math.sin(yaw[env, n])
                front = xy[env, n] + (CAR_HALF[0] + 0.05) * np.array([c, s])
                aim = sapien.math.shortest_rotation([1, 0, 0], [c, s, BEAM_PITCH])
                entity.set_pose(sapien.Pose([float(front[0]), float(front[1]), LAMP_HEIGHT_M], aim))
                if self.lit[b][j] == -1:
                    spot.color = HEADLIGHT
                self.lit[b][j] = n
