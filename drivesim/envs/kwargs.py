"""The env kwargs drivesim passes through to ManiSkill, checked before any scene is built."""
from __future__ import annotations

import inspect
from typing import Any, Mapping, Sequence

from mani_skill.envs.sapien_env import BaseEnv
from mani_skill.envs.utils.system.backend import parse_backend_device_id, sim_backend_name_mapping

from drivesim.maniskill_adapter import requested_max_episode_steps
from drivesim.world.vehicle import VehicleConfig

CONTROL_FREQ = 20  # Hz, dt = 0.05 s as the CARLA leaderboard
# kwargs DriveSimBaseEnv accepts: its own plus ManiSkill's (robot_uids is fixed to "none")
ENV_KWARGS = frozenset(set(inspect.signature(BaseEnv.__init__).parameters) - {"self", "robot_uids"}
                       | {"sensors", "vehicle", "world", "chase_camera", "torch_threads"})


def check_maniskill_kwargs(kwargs: Mapping[str, Any], robot_uids: str, render_modes: Sequence[str],
                            vehicle: VehicleConfig) -> None:
    """Reject ManiSkill kwargs drivesim does not support, naming the key."""
    for key in kwargs:
        if key not in ENV_KWARGS:
            raise ValueError(f"{key}: unknown env kwarg (valid: {', '.join(sorted(ENV_KWARGS))})")
    _check_positive_int("num_envs", kwargs.get("num_envs", 1))
    max_steps = requested_max_episode_steps()
    if max_steps is not None:
        _check_positive_int("max_episode_steps", max_steps)
    backend = kwargs.get("sim_backend", "auto")  # render_backend also takes device strings, SAPIEN checks those
    if not isinstance(backend, str) or backend != "auto" and parse_backend_device_id(backend)[0] not in sim_backend_name_mapping:
        raise ValueError(f"sim_backend: must be one of {('auto', *sim_backend_name_mapping)} "
                         f"(optionally ':<device id>'), got {backend!r}")
    control_freq = dict(kwargs.get("sim_config") or {}).get("control_freq", CONTROL_FREQ)
    if control_freq != CONTROL_FREQ:
        raise ValueError(f"sim_config.control_freq: drivesim controls at {CONTROL_FREQ} Hz, got {control_freq}")
    render_mode = kwargs.get("render_mode")
    if render_mode is not None and render_mode not in render_modes:
        raise ValueError(f"render_mode: must be one of {tuple(render_modes)} or None, got {render_mode!r}")
    if robot_uids != "none":
        raise ValueError(f"robot_uids: drivesim envs have no robot, got {robot_uids!r}")
    if abs(vehicle.dt - 1.0 / CONTROL_FREQ) > 1e-9:
        raise ValueError(f"vehicle.dt: must be {1.0 / CONTROL_FREQ} (control runs at {CONTROL_FREQ} Hz)")


def _check_positive_int(key: str, value: Any) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"{key}: must be a positive integer, got {value!r}")
