"""DriveSim-LaneKeep-v0: drive the route in lane at the target speed."""
from __future__ import annotations

from typing import Any

import torch
from mani_skill.utils.registration import register_env

from drivesim.envs.town_env import DriveSimTownEnv
from drivesim.world.vehicle import SPEED
from scenes.configtools import config_error


@register_env("DriveSim-LaneKeep-v0", max_episode_steps=3000)
class LaneKeepEnv(DriveSimTownEnv):
    """Drive a town route in lane at the target speed (paper section 4.6.1).

    **Description**: the ego starts at one of the town's four starts and must follow that
    start's route (>= 300 m, through junction turns) to its end, keeping to its lane and
    to ``target_speed`` (capped by the lane's speed limit), among light IDM traffic.

    **Randomizations**: the start (``start="random"``: one of Start 1-4 per episode), NPC
    spawn positions, desired speeds and turning choices (``traffic_density`` vehicles per
    km of road lane), LiDAR noise when configured. All drawn from ``reset(seed)``.

    **Success / termination**: success when the route's end is reached (within 2 m);
    terminated on a collision (vehicle or static), driving off the road, or leaving the route
    (more than 8 m from it, e.g. a wrong turn); truncated at
    ``max_episode_steps`` (default 3000 = 150 s).

    **Reward terms** (``info["reward_<term>"]``, weights overridable with ``rewards={...}``):

      - ``progress``: metres gained along the route per step / (target speed · dt), clipped to [-1, 1] (no gain from speeding);
      - ``speed``: −|v − v_target| / v_target;
      - ``lateral``: −|lateral error to the route| / (lane width / 2), clipped at 2;
      - ``heading``: −|heading error to the lane| / (π/4), clipped at 2;
      - ``smooth``: −|change of the steering angle| / max steer;
      - ``lane_invasion``: −1 on each crossing of a lane marking;
      - ``collision``: −1 on a collision; ``off_road``: −1 when leaving the road or the route;
      - ``success``: +1 when the route is completed.
    """

    DEFAULT_REWARDS = {"progress": 1.0, "speed": 0.3, "lateral": 0.3, "heading": 0.2, "smooth": 0.1,
                       "lane_invasion": 2.0, "collision": 50.0, "off_road": 50.0, "success": 20.0}
    DEFAULT_TRAFFIC_DENSITY = 2.0

    def __init__(self, *args: Any, target_speed: float = 8.0, **kwargs: Any):
        if isinstance(target_speed, bool) or not isinstance(target_speed, (int, float)) or not 0.5 <= target_speed <= 30:
            raise config_error("target_speed", f"must be a number in [0.5, 30] m/s, got {target_speed!r}")
        self.target_speed = float(target_speed)
        super().__init__(*args, **kwargs)

    def target_speeds(self) -> torch.Tensor:
        return torch.clamp(self.m["speed_limit"], max=self.target_speed)

    def reward_terms(self, info: dict) -> dict[str, torch.Tensor]:
        w = self.reward_weights
        v = self.vehicle.state[:, SPEED]
        v_t = self.target_speeds()
        return {
            "progress": w["progress"] * self.progress_rate(v_t),
            "speed": -w["speed"] * (v - v_t).abs() / v_t,
            **self.driving_terms(),
            "success": w["success"] * info["success"].float(),
        }
