"""The ``radar`` sensor: forward detections with range, azimuth, altitude and radial velocity.

The beam grid is one small inverse-depth camera (the LiDAR ring's shader pack). What a beam
hit is found by testing its point against the NPCs' boxes as shown this step, so the radial
velocity comes from the actors' true velocities, as CARLA's radar computes it.
"""
from __future__ import annotations

import math
from typing import Any, Sequence

import gymnasium as gym
import numpy as np
import torch
from mani_skill.sensors.camera import CameraConfig

from drivesim.sensors.base import Pictures, Sensor, mount_pose, register_sensor
from drivesim.sensors.config import RadarConfig
from drivesim.sensors.shader_packs import ring_shader_config
from drivesim.sensors.textures import INVERSE_DEPTH_MAP
from drivesim.world.vehicle import SPEED, X, Y, YAW
from scenes.scenery import CAR_HALF

RADAR = "radar"  # camera uid
#: detection columns
RANGE, AZIMUTH, ALTITUDE, VELOCITY = range(4)
#: a point this close to an NPC's box (m) belongs to it (the box bounds the car's two visual boxes)
BOX_MARGIN = 0.3
CAR_TOP = 1.75  # m above the ground: the NPC cabin's roof


class RadarBeams:
    """The beam grid of a :class:`RadarConfig`: camera intrinsics and each pixel's direction."""

    def __init__(self, cfg: RadarConfig, device: torch.device):
        h, w = cfg.rows, cfg.cols
        self.fx = (w / 2.0) / math.tan(math.radians(cfg.horizontal_fov_deg) / 2.0)
        self.fy = (h / 2.0) / math.tan(math.radians(cfg.vertical_fov_deg) / 2.0)
        self.cx, self.cy = w / 2.0, h / 2.0
        rows, cols = torch.meshgrid(torch.arange(h, dtype=torch.float64), torch.arange(w, dtype=torch.float64),
                                    indexing="ij")
        left = (-((cols + 0.5) - self.cx) / self.fx).reshape(-1)  # per unit of depth along the axis
        up = (-((rows + 0.5) - self.cy) / self.fy).reshape(-1)
        ray = torch.stack([torch.ones_like(left), left, up], -1)
        self.ray_length = ray.norm(dim=-1).float().to(device)  # range per metre of depth, (P,)
        self.direction = (ray / ray.norm(dim=-1, keepdim=True)).float().to(device)  # sensor frame, (P, 3)
        self.azimuth = torch.atan2(left, torch.ones_like(left)).float().to(device)
        self.altitude = torch.atan2(up, torch.sqrt(1.0 + left ** 2)).float().to(device)

    def intrinsic(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])


def radial_velocity(points: torch.Tensor, beam_xy: torch.Tensor, ego: torch.Tensor,
                    npc: dict | None) -> torch.Tensor:
    """(B, P) velocity of what each beam hit relative to the sensor, along the beam (+ receding).

    ``points`` (B, P, 3): world positions of the hits (z above the ground); ``beam_xy`` (B, P, 2): the beams' unit
    world directions projected on the ground; ``ego`` (B, 6): the vehicle state; ``npc``: the
    env's ``npc_view`` (xy, yaw, v, active) or None (no traffic). A hit inside an active NPC's box
    moves with that NPC; anything else is static."""
    ego_v = ego[:, SPEED, None] * torch.stack([ego[:, YAW].cos(), ego[:, YAW].sin()], -1)  # (B, 2)
    target_v = torch.zeros_like(beam_xy)
    if npc is not None and npc["xy"].shape[1] > 0:
        c, s = npc["yaw"].cos()[:, None], npc["yaw"].sin()[:, None]  # (B, 1, M)
        d = points[:, :, None, :2] - npc["xy"][:, None]  # (B, P, M, 2)
        along, across = d[..., 0] * c + d[..., 1] * s, -d[..., 0] * s + d[..., 1] * c
        inside = (along.abs() <= float(CAR_HALF[0]) + BOX_MARGIN) & (across.abs() <= float(CAR_HALF[1]) + BOX_MARGIN) \
            & (points[..., 2, None] <= CAR_TOP + BOX_MARGIN) & npc["active"][:, None]
        hit, k = inside.any(-1), inside.float().argmax(-1)  # (B, P): the first box that holds the point
        v = npc["v"].gather(1, k) * hit  # (B, P)
        yaw = npc["yaw"].gather(1, k)
        target_v = v[..., None] * torch.stack([yaw.cos(), yaw.sin()], -1)
    return ((target_v - ego_v[:, None]) * beam_xy).sum(-1)


@register_sensor("radar")
class RadarSensor(Sensor):
    """float32 (B, num_detections, 4): (range, azimuth, altitude, radial velocity) per row, all-zero
    rows where fewer beams hit (see :class:`RadarConfig`)."""

    Config = RadarConfig

    def __init__(self, cfg: RadarConfig, suite: Any, device: torch.device):
        super().__init__(cfg, suite, device)
        self.beams = RadarBeams(cfg, device)
        self._origin = torch.tensor(cfg.mount_xyz, dtype=torch.float32, device=device)  # facing forward

    def camera_configs(self, mount: Any) -> list[CameraConfig]:
        cfg = self.cfg
        return [CameraConfig(RADAR, mount_pose(cfg.mount_xyz), cfg.cols, cfg.rows, intrinsic=self.beams.intrinsic(),
                             near=0.05, far=cfg.range_m * 1.5, mount=mount, shader_config=ring_shader_config())]

    def reads_cameras(self) -> Sequence[str]:
        return [RADAR]

    def space(self) -> gym.Space:
        return gym.spaces.Box(-np.inf, np.inf, (self.cfg.num_detections, 4), np.float32)

    def read(self, pictures: Pictures, env: Any, generator: torch.Generator | None) -> torch.Tensor:
        return self.detect(pictures[RADAR][INVERSE_DEPTH_MAP], env.vehicle.state, getattr(env, "npc_view", None),
                           generator)

    def detect(self, inverse_depth: torch.Tensor, ego: torch.Tensor, npc: dict | None,
               generator: torch.Generator | None = None) -> torch.Tensor:
        """Detections from the radar camera's inverse depth (B, rows, cols[, 1]), the ego state
        (B, 6) and the NPCs shown this step."""
        cfg, beams = self.cfg, self.beams
        inv = inverse_depth.to(self.device, torch.float32).reshape(-1, cfg.rows * cfg.cols)
        b = inv.shape[0]
        rng = torch.where(inv > 0, beams.ray_length / inv.clamp_min(1e-12), torch.full_like(inv, math.inf))
        valid = rng <= cfg.range_m
        rng = torch.where(valid, rng, torch.zeros_like(rng))
        # sensor frame -> ego frame -> world (the ego's pose this frame)
        dir_ego = beams.direction  # (P, 3): the sensor faces along the ego's x axis
        pts = rng[..., None] * dir_ego + self._origin  # (B, P, 3)
        c, s = ego[:, YAW].cos()[:, None], ego[:, YAW].sin()[:, None]
        world = torch.stack([ego[:, X, None] + c * pts[..., 0] - s * pts[..., 1],
                             ego[:, Y, None] + s * pts[..., 0] + c * pts[..., 1], pts[..., 2]], -1)
        beam_xy = torch.stack([c * dir_ego[:, 0] - s * dir_ego[:, 1], s * dir_ego[:, 0] + c * dir_ego[:, 1]], -1)
        velocity = torch.where(valid, radial_velocity(world, beam_xy, ego.float(), npc), torch.zeros_like(rng))
        if cfg.range_noise_m > 0:  # a noisy hit keeps a positive range: range 0 means no detection
            noisy = rng + cfg.range_noise_m * torch.randn(rng.shape, generator=generator, device=self.device)
            rng = torch.where(valid, noisy.clamp_min(0.01), rng)
        if cfg.velocity_noise_mps > 0:
            velocity = velocity + cfg.velocity_noise_mps * torch.randn(velocity.shape, generator=generator,
                                                                       device=self.device)
        # num_detections beams at random, hits first: random keys in [0, 1), misses pushed past 1
        keys = torch.rand((b, rng.shape[1]), generator=generator, device=self.device) + (~valid).float()
        pick = keys.argsort(dim=1)[:, :cfg.num_detections]
        rows = torch.stack([rng, beams.azimuth.expand(b, -1), beams.altitude.expand(b, -1), velocity], -1)
        out = rows.gather(1, pick[..., None].expand(-1, -1, 4))
        return torch.where(valid.gather(1, pick)[..., None], out, torch.zeros_like(out))
