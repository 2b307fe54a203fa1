"""Colour randomisation (``world.randomize_colours``), a domain-randomisation switch: every
reset repaints the buildings, the parked cars and the NPC vehicles from the episode's seed, so a
policy cannot key on one town's palette. Off by default."""
from __future__ import annotations

import colorsys
from typing import Any

import numpy as np

from drivesim.maniskill_adapter import actor_entities

#: actor-name prefixes and the (saturation, value) ranges their colours are drawn from
PAINTED = (("town_building", (0.05, 0.35), (0.35, 0.9)), ("town_car", (0.3, 0.9), (0.2, 0.9)),
           ("npc_", (0.3, 0.9), (0.2, 0.9)))


def random_colour(rng: np.random.Generator, saturation: tuple[float, float], value: tuple[float, float]) -> list[float]:
    """An RGBA colour of any hue with saturation and value drawn from their ranges."""
    rgb = colorsys.hsv_to_rgb(float(rng.random()), float(rng.uniform(*saturation)), float(rng.uniform(*value)))
    return [*rgb, 1.0]


def randomize_colours(scene: Any, rng: np.random.Generator) -> dict[str, list[float]]:
    """Repaint the painted actors of ``scene`` (every sub-scene alike); returns name -> colour."""
    painted = {}
    for name, actor in scene.actors.items():
        ranges = next(((s, v) for prefix, s, v in PAINTED if name.startswith(prefix)), None)
        if ranges is None:
            continue
        colour = random_colour(rng, *ranges)
        for entity in actor_entities(actor):
            for comp in entity.components:
                for shape in getattr(comp, "render_shapes", ()):
                    for part in shape.parts:
                        part.material.base_color = colour
        painted[name] = colour
    return painted
