"""The ``state`` sensor: speed, steering, acceleration and a route signal (privileged waypoints,
or the junction command)."""
from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import torch
import torch.nn.functional as F

from drivesim.roads.route_plan import to_ego_frame
from drivesim.roads.route_tracker import COMMANDS
from drivesim.sensors.base import Pictures, Sensor, register_sensor
from drivesim.sensors.config import EGO_ENTRIES, StateConfig
from drivesim.world.vehicle import ACCEL, SPEED, STEER


@register_sensor("state")
class StateSensor(Sensor):
    """float32 (B, D): [speed, steering, acceleration (those ``ego`` names), then the route
    signal] laid out as :meth:`StateConfig.layout` names it. ``route: waypoints`` appends the
    next K route waypoints
    (x, y) in the ego frame (2K values: the route's geometry, a privileged signal); ``route:
    command`` appends the next junction's command one-hot (follow, left, straight, right) and the
    distance to its entry (5 values, no geometry); ``route: target`` the sparse plan's next point
    (x, y) in the ego frame, then the command (7 values, no lane geometry); ``traffic_light`` the ego's light one-hot and
    the stop line's distance (4 values, privileged). Computed from the simulator state while the
    frame renders; after a reset, when it is read."""

    Config = StateConfig

    def __init__(self, cfg: StateConfig, suite: Any, device: torch.device):
        super().__init__(cfg, suite, device)
        self._prepared: torch.Tensor | None = None
        columns = {"speed": SPEED, "steering": STEER, "acceleration": ACCEL}
        self._ego_columns = [columns[name] for name in EGO_ENTRIES if name in cfg.ego]

    def space(self) -> gym.Space:
        return gym.spaces.Box(-np.inf, np.inf, (self.cfg.dim,), np.float32)

    def vector(self, env: Any, generator: torch.Generator | None = None) -> torch.Tensor:
        s = env.vehicle.state
        k = self.cfg.num_waypoints
        parts = [s[:, self._ego_columns]]
        if self.cfg.route == "waypoints" and k > 0:
            parts.append(env.route.next_waypoints_ego(k, s).reshape(env.num_envs, 2 * k))
        if self.cfg.route == "target":
            noise = None
            if self.cfg.target_noise_m > 0.0:
                noise = torch.randn(s.shape[0], 2, generator=generator, device=s.device, dtype=s.dtype) \
                    * self.cfg.target_noise_m
            target = env.route.plan.target(env.route.s, self.cfg.target_min_ahead_m)
            parts.append(to_ego_frame(target, s, noise).to(s.dtype))
        if self.cfg.route in ("command", "target"):
            command, distance = env.route.command(self.cfg.command_horizon_m)
            parts += [F.one_hot(command, len(COMMANDS)).to(s.dtype), distance[:, None].to(s.dtype)]
        if self.cfg.traffic_light:
            parts.append(self._light(env, s.dtype))
        return torch.cat(parts, dim=1)

    def _light(self, env: Any, dtype: torch.dtype) -> torch.Tensor:
        """(B, 4): the ego's light one-hot (green, amber, red) and the stop line's distance."""
        horizon = self.cfg.command_horizon_m
        lights = getattr(env, "lights", None)
        if lights is None:
            out = torch.zeros(env.num_envs, 4, dtype=dtype, device=env.device)
            out[:, 3] = horizon
            return out
        colour, line = lights.ego_lights(env._ego_lane, env._ego_s, env.vehicle_cfg.length / 2)
        one_hot = F.one_hot((colour + 1).clamp_min(0), 4)[:, 1:].to(dtype)  # -1 (none) -> all zero
        return torch.cat([one_hot, line.clamp(-5.0, horizon)[:, None].to(dtype)], 1)

    def during_render(self, env: Any, generator: torch.Generator | None) -> None:
        self._prepared = self.vector(env, generator)

    def read(self, pictures: Pictures, env: Any, generator: torch.Generator | None) -> torch.Tensor:
        out, self._prepared = self._prepared, None
        return out if out is not None else self.vector(env, generator)
