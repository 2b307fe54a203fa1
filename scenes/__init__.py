"""Procedural towns as data: specs, road network, lane graph, scenery meshes, starts and routes.

Pure numpy: this package never imports SAPIEN, drivesim or policies.
"""
from scenes.lane_graph import Lane, LaneGraph, LaneQuery, Route
from scenes.mesh import Mesh
from scenes.presets import PRESETS, SPLITS, load_town, preset_spec, random_spec, resolve_spec, split_seeds
from scenes.scenery import MATERIALS, OBSTACLE_KINDS, Obstacles
from scenes.spec import TownSpec
from scenes.town import Start, Town, build_town

__all__ = ["Lane", "LaneGraph", "LaneQuery", "Route", "Mesh", "PRESETS", "SPLITS", "load_town", "preset_spec",
           "random_spec", "resolve_spec", "split_seeds", "MATERIALS", "OBSTACLE_KINDS", "Obstacles", "TownSpec",
           "Start", "Town", "build_town"]
