"""Build a `scenes.Town` into a SAPIEN scene (plain `sapien.Scene` or ManiSkill's `ManiSkillScene`).

Static scenery becomes one visual-only static actor per material (the town's meshes are
already merged per material), so a town costs a handful of draw calls. Collisions with
scenery are tested geometrically against `town.obstacles` by the environment, not by PhysX.
Meshes go through small OBJ files in a cache folder keyed by the town's digest, because
that is the loader path both SAPIEN's and ManiSkill's actor builders share (ManiSkill
builds one copy per parallel sub-scene from the same record).
"""
from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import sapien

from drivesim.world.weather import SHADOW_DEPTH_M, SHADOW_MAP_SIZE
from scenes import Town
from scenes.mesh import Mesh
from scenes.scenery import CAR_COLOURS, CAR_HALF

SKY_TOP = np.array([0.38, 0.58, 0.86], dtype=np.float32)
SKY_HORIZON = np.array([0.78, 0.86, 0.95], dtype=np.float32)


def mesh_cache_dir() -> Path:
    return Path(os.environ.get("DRIVESIM_CACHE", Path.home() / ".cache" / "drivesim")) / "meshes"


def write_town_meshes(town: Town, cache_dir: Path | None = None) -> dict[str, Path]:
    """OBJ file per material, written once per town digest (atomic: temp file + rename)."""
    folder = (cache_dir or mesh_cache_dir()) / town.digest()[:20]
    folder.mkdir(parents=True, exist_ok=True)
    paths = {}
    for name, mesh in town.meshes.items():
        path = folder / f"{name}.obj"
        if not path.exists():
            fd, tmp = tempfile.mkstemp(dir=folder, suffix=".tmp")
            with os.fdopen(fd, "w") as f:
                f.write(mesh.to_obj())
            os.replace(tmp, path)
        paths[name] = path
    return paths


def mesh_actor(scene: Any, mesh: Mesh, rgba: tuple[float, ...], name: str, kinematic: bool = False,
               pose: sapien.Pose | None = None) -> Any:
    """One visual-only actor of ``mesh`` in one material (static, or kinematic to move it): a
    merged mesh is one draw per camera where separate boxes are one each. The OBJ is cached
    by its content."""
    text = mesh.to_obj()
    folder = mesh_cache_dir() / "parts"
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{hashlib.sha256(text.encode()).hexdigest()[:20]}.obj"
    if not path.exists():
        fd, tmp = tempfile.mkstemp(dir=folder, suffix=".tmp")
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, path)
    builder = scene.create_actor_builder()
    builder.add_visual_from_file(str(path), material=sapien.render.RenderMaterial(base_color=list(rgba), roughness=0.8))
    builder.set_initial_pose(pose or sapien.Pose())
    return builder.build_kinematic(name=name) if kinematic else builder.build_static(name=name)


def build_npc_car(scene: Any, k: int, hidden_z: float, headlamps: bool = False) -> Any:
    """NPC car ``k``: a kinematic body and cabin in its colour, parked at ``hidden_z`` until shown;
    with ``headlamps`` two lamps at its front (shapes 2 and 3, lit at night by
    :func:`drivesim.world.headlights.paint_headlamps`)."""
    colour = CAR_COLOURS[k % len(CAR_COLOURS)]
    b = scene.create_actor_builder()
    mat = sapien.render.RenderMaterial(base_color=[*colour, 1.0], roughness=0.5)
    b.add_box_visual(pose=sapien.Pose([0, 0, 0.65]), half_size=[CAR_HALF[0], CAR_HALF[1], 0.4], material=mat)
    b.add_box_visual(pose=sapien.Pose([-0.3, 0, 1.37]), half_size=[1.2, 0.85, 0.32], material=mat)
    if headlamps:
        for side in (-1, 1):  # one material each: they are repainted
            lamp = sapien.render.RenderMaterial(base_color=[0.7, 0.7, 0.65, 1.0])
            b.add_box_visual(pose=sapien.Pose([CAR_HALF[0] + 0.01, side * (CAR_HALF[1] - 0.25), 0.8]),
                             half_size=[0.02, 0.15, 0.08], material=lamp)
    b.initial_pose = sapien.Pose([0, 0, hidden_z])
    return b.build_kinematic(name=f"npc_{k}")


def build_town(scene: Any, town: Town, cache_dir: Path | None = None, name_prefix: str = "town") -> list[Any]:
    """Add the town's static scenery to ``scene``; returns the built actors."""
    actors = []
    for name, path in write_town_meshes(town, cache_dir).items():
        rgba = town.materials[name]
        material = sapien.render.RenderMaterial(base_color=list(rgba), roughness=0.85, metallic=0.0)
        builder = scene.create_actor_builder()
        builder.add_visual_from_file(str(path), material=material)
        builder.set_initial_pose(sapien.Pose())
        actors.append(builder.build_static(name=f"{name_prefix}_{name}"))
    return actors


def setup_lighting(scene: Any, shadows: bool = False, shadow_extent_m: float = 40.0) -> None:
    """Daylight: ambient plus one sun. With ``shadows`` the sun's shadow map covers a square of
    ``2 × shadow_extent_m`` around its position (`drivesim.world.weather.follow_sun` moves it with the
    ego); off by default for cost (``drivesim-bench render`` measures it)."""
    scene.set_ambient_light([0.42, 0.42, 0.45])
    scene.add_directional_light([0.35, 0.25, -1.0], [1.6, 1.55, 1.45], shadow=shadows, shadow_scale=shadow_extent_m,
                                shadow_near=-SHADOW_DEPTH_M, shadow_far=SHADOW_DEPTH_M, shadow_map_size=SHADOW_MAP_SIZE)


def composite_sky(rgb: np.ndarray, hit: np.ndarray) -> np.ndarray:
    """Fill pixels where no surface was hit with a vertical sky gradient.

    ``rgb`` is (..., H, W, 3) uint8, ``hit`` (..., H, W) bool. The renderer's background is
    not a sky (SAPIEN's rasteriser ignores cubemaps), so the sky is composited afterwards."""
    h = rgb.shape[-3]
    t = np.linspace(0.0, 1.0, h, dtype=np.float32)[:, None, None]
    sky = ((1 - t) * SKY_TOP + t * SKY_HORIZON) * 255.0
    sky = np.broadcast_to(sky.astype(np.uint8), rgb.shape)
    return np.where(hit[..., None], rgb, sky)
