"""Colour randomisation: off by default; on, every reset repaints the buildings and cars from the
episode's seed (the same seed, the same colours) within their saturation and value ranges."""
import colorsys

import gymnasium as gym
import pytest

import drivesim  # noqa: F401
from drivesim.world.colours import PAINTED
from drivesim.evaluation import NO_SENSORS
from drivesim.maniskill_adapter import actor_entities
from scenes.scenery import MATERIALS


def _colour(env, name: str) -> list[float]:
    entity = actor_entities(env.unwrapped.scene.actors[name])[0]
    comp = next(c for c in entity.components if getattr(c, "render_shapes", None))
    return [round(x, 5) for x in comp.render_shapes[0].parts[0].material.base_color]


@pytest.mark.slow
def test_colours_are_repainted_per_episode_seed_within_their_ranges():
    plain = gym.make("DriveSim-LaneKeep-v0", town="Town01", start=1, sensors=NO_SENSORS)
    plain.reset(seed=0)
    assert _colour(plain, "town_building_0") == [round(x, 5) for x in MATERIALS["building_0"]]
    plain.close()
    env = gym.make("DriveSim-LaneKeep-v0", town="Town01", start=1, sensors=NO_SENSORS,
                   world={"randomize_colours": True})
    names = [n for n in env.unwrapped.scene.actors if any(n.startswith(p) for p, _, _ in PAINTED)]
    assert any(n.startswith("npc_") for n in names) and any(n.startswith("town_building") for n in names)
    seen = []
    for seed in (0, 1, 0):
        env.reset(seed=seed)
        seen.append({n: _colour(env, n) for n in names})
    env.close()
    assert seen[0] == seen[2] and seen[0] != seen[1]
    for name, rgba in seen[1].items():
        _, (s_lo, s_hi), (v_lo, v_hi) = next(p for p in PAINTED if name.startswith(p[0]))
        _, s, v = colorsys.rgb_to_hsv(*rgba[:3])
        assert s_lo - 1e-4 <= s <= s_hi + 1e-4 and v_lo - 1e-4 <= v <= v_hi + 1e-4, (name, rgba)
