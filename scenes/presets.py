"""Preset towns (Town01-Town04, YAML files beside this module), random towns from a seed,
and `load_town` which accepts any of them or a YAML path."""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np

from scenes.spec import TownSpec
from scenes.town import Town, build_town

PRESET_DIR = Path(__file__).parent / "presets"
PRESETS = ("Town01", "Town02", "Town03", "Town04")
# Disjoint seed ranges for random towns, so a policy can be tested on towns it never saw and
# chosen on others ("val") than those it is tested on.
SPLITS = {"train": (0, 1_000_000), "test": (1_000_000, 2_000_000), "val": (2_000_000, 3_000_000)}


def town_split(town: str) -> str | None:
    """The split of a random town's seed ("random:SEED"); None for a preset or a file."""
    if not town.startswith("random:"):
        return None
    seed = int(town.split(":", 1)[1])
    return next((name for name, (lo, hi) in SPLITS.items() if lo <= seed < hi), None)


def preset_spec(name: str) -> TownSpec:
    if name not in PRESETS:
        raise ValueError(f"unknown town {name!r}; presets are {list(PRESETS)} (or 'random:SEED', or a .yaml path)")
    return TownSpec.from_yaml(PRESET_DIR / f"{name}.yaml")


def random_spec(seed: int) -> TownSpec:
    """A random town: topology, size, lanes, curvature and density all drawn from ``seed``."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"random town seed must be a non-negative integer, got {seed!r}")
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([0xD71E, int(seed)])))
    topology = str(rng.choice(["grid", "grid", "loop"]))
    lanes = int(rng.choice([1, 1, 2]))
    if topology == "loop":
        blocks = (2, int(rng.choice([2, 4])))
    else:
        blocks = (int(rng.integers(2, 5)), int(rng.integers(2, 4)))
    block = float(rng.uniform(70.0, 110.0)) + 15.0 * (lanes - 1)
    return TownSpec(
        name=f"random:{int(seed)}",
        topology=topology,
        blocks=blocks,
        block_size=round(block, 1),
        lanes_per_direction=lanes,
        curve_amplitude=round(float(rng.choice([0.0, rng.uniform(3.0, 0.1 * block)])), 1),
        removed_roads=int(rng.integers(0, 3)) if topology == "grid" else 0,
        speed_limit_kmh=float(rng.choice([30.0, 40.0, 50.0])),
        building_density=round(float(rng.uniform(0.5, 1.0)), 2),
        parked_car_density=round(float(rng.uniform(0.0, 0.3)), 2),
        loop_margin=round(float(rng.uniform(40.0, 80.0)), 1),
        seed=int(seed),
    )


def split_seeds(split: str, count: int, offset: int = 0) -> list[int]:
    """``count`` random-town seeds of a split ("train", "test" or "val"), from ``offset`` on."""
    if split not in SPLITS:
        raise ValueError(f"split must be one of {list(SPLITS)}, got {split!r}")
    lo, hi = SPLITS[split]
    if offset < 0 or lo + offset + count > hi:
        raise ValueError(f"split {split!r} holds {hi - lo} seeds; offset {offset} + count {count} exceeds it")
    return list(range(lo + offset, lo + offset + count))


def resolve_spec(town: str | TownSpec) -> TownSpec:
    """A TownSpec from a preset name, 'random:SEED', a YAML path, or a TownSpec."""
    if isinstance(town, TownSpec):
        return town
    if not isinstance(town, str):
        raise ValueError(f"town must be a preset name, 'random:SEED', a .yaml path or a TownSpec, got {town!r}")
    if town.startswith("random:"):
        try:
            seed = int(town.split(":", 1)[1])
        except ValueError:
            raise ValueError(f"town {town!r}: expected 'random:SEED' with an integer seed") from None
        return random_spec(seed)
    if town.endswith((".yaml", ".yml")):
        return TownSpec.from_yaml(town)
    return preset_spec(town)


@lru_cache(maxsize=16)
def _cached(spec: TownSpec) -> Town:
    return build_town(spec)


def load_town(town: str | TownSpec) -> Town:
    """Build (and cache per process) the town named by ``town``; see `resolve_spec`."""
    return _cached(resolve_spec(town))
