"""Scripted expert: Stanley steering on the route plus speed control that keeps a safe gap.

It reads privileged state from the env (`DriveSimTaskEnv.privileged_state()`: ego pose and
speed, route, the nearest vehicle ahead on the route) and returns actions for all envs at
once. It is the baseline every evaluation compares with, and proof the tasks are drivable.
"""
from __future__ import annotations

from dataclasses import dataclass

import torch

from drivesim.roads.geometry import angle_difference
from drivesim.world.vehicle import VehicleConfig, least_braking

@dataclass
class ExpertConfig:
    stanley_gain: float = 1.5  # cross-track gain (1/s)
    stanley_soft: float = 1.0  # m/s added to the speed so the gain stays finite at standstill
    lateral_accel: float = 3.0  # m/s^2 allowed in curves
    curve_horizon: float = 30.0
    time_headway: float = 1.5  # s to the vehicle ahead (inside Follow's 1-3 s safe band)
    min_gap: float = 3.0  # m standstill gap
    speed_gain: float = 0.6  # pedal per m/s of speed error
    comfortable_brake: float = 3.0


def pedal_towards(target_speed: torch.Tensor, speed: torch.Tensor, vehicle: VehicleConfig,
                  gain: float = ExpertConfig.speed_gain) -> torch.Tensor:
    """The expert's speed law: the pedal for ``target_speed`` at ``speed`` (both m/s),
    proportional, clamped to [-1, 1], braking no harder than what stops the car within one step
    (a stopped car's label is the least brake that holds it, not a full brake)."""
    return least_braking((gain * (target_speed - speed)).clamp(-1.0, 1.0), speed, vehicle)


class ScriptedExpert:
    """Batched expert for a DriveSim task env (the unwrapped ManiSkill env)."""

    def __init__(self, env, cfg: ExpertConfig | None = None):
        self.env = env.unwrapped if hasattr(env, "unwrapped") else env
        self.cfg = cfg or ExpertConfig()

    def act(self) -> torch.Tensor:
        """The actions (B, 2): [steer, pedal] in [-1, 1]."""
        return self.plan()[0]

    def plan(self) -> tuple[torch.Tensor, torch.Tensor]:
        """``(actions (B, 2), target speed (B,))``: the speed (m/s) its pedal steers towards, the
        lowest of the limit, the curve ahead, the route end and the gap ahead (which counts a red
        light's stop line): what a driver must read off the scene to set the pedal."""
        cfg, st = self.cfg, self.env.privileged_state()
        veh = self.env.vehicle_cfg
        routes = st["routes"]
        x, y, yaw, v = st["rear_xy"][:, 0], st["rear_xy"][:, 1], st["yaw"], st["speed"]
        progress = st["progress"]

        # --- steering: Stanley on the front axle (heading error to the path + cross-track term),
        # which holds the car body inside its lane through tight junction turns
        front = torch.stack([x + veh.wheelbase * torch.cos(yaw), y + veh.wheelbase * torch.sin(yaw)], -1)
        s_front, lat_front = routes.project(front[:, None], progress - 2.0, progress + 10.0)
        path_yaw = routes.heading_at(s_front + 1.0)[:, 0]
        heading_err = angle_difference(path_yaw, yaw)
        delta = heading_err + torch.atan2(-cfg.stanley_gain * lat_front[:, 0], v + cfg.stanley_soft)
        steer = (delta / veh.max_steer).clamp(-1.0, 1.0)

        # --- speed: the lowest of the limit, the curve ahead, the route end and the gap ahead
        v_target = st["speed_limit"].clone()
        # curves ahead: the curve's speed, reached by comfortable braking over the distance to it
        dist_ahead, kappa = routes.curvature_profile(progress, cfg.curve_horizon)
        v_curve = torch.sqrt(cfg.lateral_accel / kappa.clamp_min(1e-4))
        v_curve = torch.sqrt(v_curve ** 2 + 2 * cfg.comfortable_brake * dist_ahead[None]).min(-1).values
        v_target = torch.minimum(v_target, v_curve)
        to_end = (routes.length - progress).clamp_min(0.0)
        v_target = torch.minimum(v_target, torch.sqrt(2 * cfg.comfortable_brake * (to_end - 1.0).clamp_min(0.0)) + 0.3)
        gap, v_lead = st["lead_gap"], st["lead_speed"]
        # speed that keeps a time headway and can still stop behind a braking leader
        safe = (gap - cfg.min_gap).clamp_min(0.0)
        v_gap = torch.minimum(safe / cfg.time_headway,
                              torch.sqrt(2 * cfg.comfortable_brake * safe + v_lead.clamp_min(0) ** 2))
        v_target = torch.minimum(v_target, v_gap)
        pedal = pedal_towards(v_target, v, veh, cfg.speed_gain)
        # a leader far closer than the standstill gap: brake fully (as least_braking allows)
        pedal = torch.where(gap < cfg.min_gap * 0.75, least_braking(torch.full_like(pedal, -1.0), v, veh), pedal)
        return torch.stack([steer, pedal], dim=-1), v_target
