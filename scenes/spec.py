"""`TownSpec`: the validated description of a procedural town (loadable from YAML).

A spec plus its seed determines a town completely (see `scenes.generate.build_town`).
Every field is checked on construction; a bad key or value raises `ValueError` naming
the field, so a typo in a YAML file never silently falls back to a default.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import yaml

from scenes.configtools import config_error, from_dict, require

TOPOLOGIES = ("grid", "loop")


@dataclass(frozen=True)
class TownSpec:
    """Parameters of a procedural town.

    Topologies:
      - ``grid``: a rectangular grid of ``blocks[0] x blocks[1]`` blocks; ``removed_roads``
        interior road segments are dropped at random (keeping every junction at degree >= 2
        and the network connected) to turn X-junctions into T-junctions; ``curve_amplitude``
        bends each road sideways by up to that many metres (avenues with curves).
      - ``loop``: the same grid as a town centre, ringed by a closed loop road
        ``loop_margin`` metres outside it, joined to the centre by four spoke roads.
    """

    name: str = "custom"
    topology: str = "grid"
    blocks: tuple[int, int] = (3, 2)
    block_size: float = 80.0
    lanes_per_direction: int = 1
    lane_width: float = 3.5
    shoulder_width: float = 2.2
    sidewalk_width: float = 3.0
    curb_height: float = 0.15
    speed_limit_kmh: float = 40.0
    curve_amplitude: float = 0.0
    removed_roads: int = 0
    loop_margin: float = 45.0
    building_density: float = 0.8
    building_height: tuple[float, float] = (6.0, 30.0)
    tree_spacing: float = 18.0
    pole_spacing: float = 30.0
    parked_car_density: float = 0.15
    seed: int = 0

    def __post_init__(self) -> None:
        _check_type("name", self.name, str)
        require(self.topology in TOPOLOGIES, "topology", f"must be one of {TOPOLOGIES}, got {self.topology!r}")
        object.__setattr__(self, "blocks", _int_pair("blocks", self.blocks, lo=1, hi=12))
        object.__setattr__(self, "building_height", _float_pair("building_height", self.building_height, lo=2.0, hi=200.0))
        _check_range("block_size", self.block_size, 30.0, 400.0)
        _check_int("lanes_per_direction", self.lanes_per_direction, 1, 3)
        _check_range("lane_width", self.lane_width, 2.5, 5.0)
        _check_range("shoulder_width", self.shoulder_width, 0.0, 5.0)
        _check_range("sidewalk_width", self.sidewalk_width, 0.5, 10.0)
        _check_range("curb_height", self.curb_height, 0.0, 0.5)
        _check_range("speed_limit_kmh", self.speed_limit_kmh, 5.0, 130.0)
        _check_range("curve_amplitude", self.curve_amplitude, 0.0, 0.2 * self.block_size)
        _check_int("removed_roads", self.removed_roads, 0, 100)
        _check_range("loop_margin", self.loop_margin, 20.0, 300.0)
        _check_range("building_density", self.building_density, 0.0, 1.0)
        _check_range("tree_spacing", self.tree_spacing, 0.0, 1000.0)
        _check_range("pole_spacing", self.pole_spacing, 0.0, 1000.0)
        _check_range("parked_car_density", self.parked_car_density, 0.0, 1.0)
        _check_int("seed", self.seed, 0, 2**63 - 1)
        if self.topology == "loop" and (self.blocks[0] % 2 or self.blocks[1] % 2):
            raise config_error("blocks", "must be even in both directions for topology 'loop' "
                               f"(the spokes leave from the middle of each side), got {list(self.blocks)}")

    # ------------------------------------------------------------------ derived values
    @property
    def speed_limit(self) -> float:
        """Speed limit in m/s."""
        return self.speed_limit_kmh / 3.6

    @property
    def road_half_width(self) -> float:
        """Centreline to curb: the lanes of one direction plus the parking shoulder."""
        return self.lanes_per_direction * self.lane_width + self.shoulder_width

    # ------------------------------------------------------------------ (de)serialisation
    @classmethod
    def from_dict(cls, data: Mapping[str, Any], prefix: str = "") -> "TownSpec":
        """Unknown keys and wrong types are named by :func:`scenes.configtools.from_dict`; the
        ranges are checked on construction."""
        return from_dict(cls, data, prefix, validate=False)

    @classmethod
    def from_yaml(cls, path: str | Path) -> "TownSpec":
        path = Path(path)
        try:
            data = yaml.safe_load(path.read_text())
        except yaml.YAMLError as exc:
            raise ValueError(f"{path}: not valid YAML: {exc}") from exc
        try:
            return cls.from_dict(data or {})
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from exc

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["blocks"] = list(self.blocks)
        d["building_height"] = list(self.building_height)
        return d

    def replace(self, **changes: Any) -> "TownSpec":
        return dataclasses.replace(self, **changes)


# Direct construction (TownSpec(...), replace) is checked here too, types included: a spec is
# hashed into town digests, so a list where a tuple belongs must not slip through.
def _check_type(key: str, value: Any, typ: type) -> None:
    require(isinstance(value, typ) and not (isinstance(value, bool) and typ is not bool), key,
            f"must be {typ.__name__}, got {type(value).__name__} {value!r}")


def _check_range(key: str, value: Any, lo: float, hi: float) -> None:
    require(not isinstance(value, bool) and isinstance(value, (int, float)), key,
            f"must be a number, got {type(value).__name__} {value!r}")
    require(lo <= float(value) <= hi, key, f"must be in [{lo}, {hi}], got {value}")


def _check_int(key: str, value: Any, lo: int, hi: int) -> None:
    require(not isinstance(value, bool) and isinstance(value, int), key,
            f"must be an integer, got {type(value).__name__} {value!r}")
    require(lo <= value <= hi, key, f"must be in [{lo}, {hi}], got {value}")


def _int_pair(key: str, value: Any, lo: int, hi: int) -> tuple[int, int]:
    require(isinstance(value, (list, tuple)) and len(value) == 2, key, f"must be a pair [nx, ny], got {value!r}")
    for i, v in enumerate(value):
        _check_int(f"{key}[{i}]", v, lo, hi)
    return (int(value[0]), int(value[1]))


def _float_pair(key: str, value: Any, lo: float, hi: float) -> tuple[float, float]:
    require(isinstance(value, (list, tuple)) and len(value) == 2, key, f"must be a pair [min, max], got {value!r}")
    for i, v in enumerate(value):
        _check_range(f"{key}[{i}]", v, lo, hi)
    require(value[0] <= value[1], key, f"must have min <= max, got {list(value)}")
    return (float(value[0]), float(value[1]))
