"""Every use of ManiSkill 3.0.1's private members, in one place (hence the ``mani-skill==3.0.1`` pin).

Each function says why the public API does not serve. The protected hooks that ManiSkill
documents for task authors (``_load_scene``, ``_initialize_episode``, ``_hidden_objects``,
``_batched_episode_rng``, ``_episode_seed``, ``_sensors``, ...) are used by the envs directly.
"""
from __future__ import annotations

import os
import sys
from typing import Any

import numpy as np
import sapien
import torch


def set_cpu_pose(actor: Any, pose: sapien.Pose) -> None:
    """Pose the one SAPIEN entity of ``actor`` in a CPU-sim scene. ``Actor.set_pose`` builds a
    batched ``Pose`` from tensors, far slower for one pose (per step, for the ego and every NPC
    car); the entity list ``_objs`` has no public accessor."""
    actor._objs[0].pose = pose


def actor_entities(actor: Any) -> list:
    """The SAPIEN entities of ``actor``, one per sub-scene (to repaint their render shapes).
    ManiSkill's ``Actor`` exposes no public list of them (``_objs``)."""
    return list(actor._objs)


def read_cpu_picture(camera: Any, texture: str) -> np.ndarray:
    """The picture ``texture`` of a CPU-rendered ManiSkill camera as SAPIEN's own fresh numpy
    array. ``Camera.get_picture`` copies it into a new torch tensor (~1.6 MB per 320x320 float
    image), and the SAPIEN camera list ``_render_cameras`` has no public accessor."""
    return camera.camera._render_cameras[0].get_picture(texture)


def gpu_apply_all(scene: Any) -> None:
    """Push the kinematic poses set this step to the GPU sim before stepping it. ManiSkill's
    ``BaseEnv.step`` does this inside ``_step_action``, which drivesim replaces (it submits the
    sensor frame in the middle of the step), and offers no public call for it."""
    scene._gpu_apply_all()


def gpu_fetch_all(scene: Any) -> None:
    """Pull the GPU sim's state back after stepping (see :func:`gpu_apply_all`)."""
    scene._gpu_fetch_all()


def initial_actor_ids(env: Any) -> list[str]:
    """Actor ids in the order of ``get_state_dict``'s flat state. ManiSkill's own ``set_state``
    reads them from ``_init_raw_state`` but then expects articulations (a robot), which a
    robot-less scene has none of."""
    return list(env._init_raw_state["actors"])


def count_elapsed_step(env: Any) -> None:
    """Advance the per-env step counter that the time limit reads. ``BaseEnv.step`` does this
    itself, and drivesim overrides ``step`` (reward before observation); ``elapsed_steps`` is a
    read-only property."""
    env._elapsed_steps += 1


def set_elapsed_steps(env: Any, value: torch.Tensor) -> None:
    """Overwrite the per-env step counters (rsl_rl randomises episode starts by writing its
    ``episode_length_buf``); ``elapsed_steps`` is a read-only property."""
    env._elapsed_steps[:] = value.to(env.device)


def gymnasium_make_frame() -> Any:
    """The frame of the ``gym.make`` call that is building this env, or None. gymnasium passes an
    env neither ``make``'s ``max_episode_steps`` nor who called ``make``; ManiSkill's own
    ``TimeLimitWrapper`` reads the caller's frame the same way, for want of any other channel."""
    frame = sys._getframe(1)
    registration = os.path.join("gymnasium", "envs", "registration.py")
    while frame is not None:
        if frame.f_code.co_name == "make" and frame.f_code.co_filename.endswith(registration):
            return frame
        frame = frame.f_back
    return None


def requested_max_episode_steps() -> Any:
    """The ``max_episode_steps`` passed to the ``gym.make`` call that is building this env, or
    None (gymnasium hands it to the ``TimeLimit`` wrapper only after the whole scene is built)."""
    frame = gymnasium_make_frame()
    return None if frame is None else frame.f_locals.get("max_episode_steps")
