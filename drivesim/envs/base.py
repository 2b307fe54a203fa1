"""DriveSimBaseEnv: a robot-less ManiSkill3 env with a kinematic ego car and its sensors."""
from __future__ import annotations

import copy
import inspect
import math
import time
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Mapping, Sequence

import gymnasium as gym
import numpy as np
import sapien
import torch
from gymnasium.vector.utils import batch_space
from mani_skill.envs.sapien_env import BaseEnv
from mani_skill.sensors.camera import CameraConfig
from mani_skill.utils.structs import Actor, Pose
from mani_skill.utils.structs.types import SimConfig

from drivesim.configtools import config_error, from_dict, require
from drivesim.sensors.config import SensorSuiteConfig
from drivesim.sensors.lidar import LidarDraws, LidarSampler
from drivesim.sensors.shader_packs import (camera_setup_scope, depth_shader_config, ring_shader_config,
                                          rgbd_shader_config)
from drivesim.vehicle import SPEED, STATE_DIM, STEER, ACCEL, VehicleConfig, VehicleModel

CONTROL_FREQ = 20  # Hz, dt = 0.05 s as the CARLA leaderboard
# kwargs DriveSimBaseEnv accepts: its own plus ManiSkill's (robot_uids is fixed to "none")
_ENV_KWARGS = frozenset(set(inspect.signature(BaseEnv.__init__).parameters) - {"self", "robot_uids"}
                        | {"sensors", "vehicle", "world", "chase_camera", "torch_threads"})


@dataclass
class BoxSpec:
    """A static box: centre and half sizes in metres (world frame), yaw in degrees, RGB(A) colour."""

    center: tuple[float, float, float]
    half_size: tuple[float, float, float]
    yaw_deg: float = 0.0
    color: tuple[float, ...] = (0.6, 0.6, 0.6)

    def validate(self, prefix: str) -> None:
        require(all(h > 0 for h in self.half_size), f"{prefix}.half_size",
                f"must be > 0, got {self.half_size}")
        require(len(self.color) in (3, 4), f"{prefix}.color", "must have 3 or 4 values")


@dataclass
class WorldConfig:
    """The default world: a flat ground square (12 triangles) plus optional boxes."""

    ground: bool = True
    ground_half_extent: float = 250.0
    ground_color: tuple[float, float, float] = (0.35, 0.35, 0.35)
    boxes: tuple[dict, ...] = ()
    box_specs: tuple[BoxSpec, ...] = field(default=(), init=False)

    def validate(self, prefix: str) -> None:
        require(self.ground_half_extent > 0, f"{prefix}.ground_half_extent",
                f"must be > 0, got {self.ground_half_extent}")
        specs = []
        for i, box in enumerate(self.boxes):
            if not isinstance(box, Mapping):
                raise config_error(f"{prefix}.boxes[{i}]", f"expected a dict, got {box!r}")
            for key in ("center", "half_size"):
                if key not in box:
                    raise config_error(f"{prefix}.boxes[{i}].{key}", "missing")
            specs.append(from_dict(BoxSpec, box, f"{prefix}.boxes[{i}]"))
        self.box_specs = tuple(specs)


def yaw_to_quat(yaw: torch.Tensor) -> torch.Tensor:
    """(B,) yaw → (B, 4) wxyz quaternion about +z."""
    half = 0.5 * yaw
    zero = torch.zeros_like(half)
    return torch.stack([torch.cos(half), zero, zero, torch.sin(half)], dim=-1)


def _mount_pose(xyz: Sequence[float], rpy_deg: Sequence[float] = (0.0, 0.0, 0.0)) -> sapien.Pose:
    pose = sapien.Pose(p=list(xyz))
    pose.set_rpy([math.radians(a) for a in rpy_deg])
    return pose


def resample_polyline(points: np.ndarray, spacing: float) -> np.ndarray:
    """Points every ``spacing`` metres of arc length along a (M, 2) polyline."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(pts) < 2:
        return pts.copy()
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    targets = np.arange(0.0, s[-1] + 1e-9, spacing)
    return np.stack([np.interp(targets, s, pts[:, 0]), np.interp(targets, s, pts[:, 1])], axis=1)


class DriveSimBaseEnv(BaseEnv):
    """Drive an ego car with RGB / depth / LiDAR / state sensors (the base of all tasks).

    **Description**: a kinematic bicycle-model car (``vehicle`` config) in a static world
    built by :meth:`_build_world` (default: flat ground plus ``world.boxes``). Action
    ``[steer, pedal]`` in [-1, 1]²; out-of-range actions are clipped and counted, NaN/inf
    raise ``ValueError``. Control at 20 Hz.

    **Randomizations**: none in the base — start poses (:meth:`_sample_start_poses`,
    default the origin heading +x) and routes (:meth:`_sample_routes`, default a straight
    line ahead) are hooks for tasks; LiDAR noise/drop-off draw from a generator reseeded by
    ``reset(seed=...)``.

    **Success / termination**: never in the base (``evaluate`` reports no success/fail);
    truncation comes from ``max_episode_steps`` at registration.

    **Reward**: zero (no terms) in the base; tasks override :meth:`compute_dense_reward`.

    Observations (dict of torch tensors, batch first): ``rgb`` uint8 (B, H, W, 3),
    ``depth`` float32 (B, H, W) metres, ``lidar`` float32 (B, N, 3) ego frame, ``state``
    float32 (B, 3 + 2K) — only the enabled sensors. Info: ``elapsed_steps``,
    ``action_clipped`` (B,) bool, ``num_clipped_actions`` (B,) int32 this episode,
    ``speed``, ``steer``, ``accel`` (B,) float32.
    """

    SUPPORTED_ROBOTS = ["none"]
    SUPPORTED_OBS_MODES = ("sensor_data",)
    SUPPORTED_REWARD_MODES = ("dense", "normalized_dense", "none")
    # ManiSkill's "sensors"/"all" modes assume its own texture layouts; drivesim offers the
    # chase camera, and the sensor images are in the observations.
    SUPPORTED_RENDER_MODES = ("rgb_array",)
    metadata = {"render_modes": ["rgb_array"], "render_fps": CONTROL_FREQ}

    ego: Actor
    """kinematic mount of the sensors (one per sub-scene; its pose is the vehicle state)"""
    ego_body: Actor
    """the visible car body, hidden while the sensors capture"""

    def __init__(
        self,
        *args: Any,
        sensors: Mapping[str, Any] | SensorSuiteConfig | None = None,
        vehicle: Mapping[str, Any] | VehicleConfig | None = None,
        world: Mapping[str, Any] | None = None,
        chase_camera: Mapping[str, Any] | None = None,
        torch_threads: int | None = 1,
        robot_uids: str = "none",
        **kwargs: Any,
    ):
        # All config validation happens here, before ManiSkill builds any scene.
        self.sensor_cfg = SensorSuiteConfig.from_dict(sensors)
        self.vehicle_cfg = VehicleConfig.from_dict(vehicle)
        self.world_cfg = from_dict(WorldConfig, world, "world")
        self.chase_cfg = from_dict(ChaseCameraConfig, chase_camera, "chase_camera")
        for key in kwargs:
            if key not in _ENV_KWARGS:
                raise ValueError(f"{key}: unknown env kwarg (valid: {', '.join(sorted(_ENV_KWARGS))})")
        control_freq = dict(kwargs.get("sim_config") or {}).get("control_freq", CONTROL_FREQ)
        if control_freq != CONTROL_FREQ:
            raise ValueError(f"sim_config.control_freq: drivesim controls at {CONTROL_FREQ} Hz, got {control_freq}")
        render_mode = kwargs.get("render_mode")
        if render_mode is not None and render_mode not in self.SUPPORTED_RENDER_MODES:
            raise ValueError(f"render_mode: must be one of {self.SUPPORTED_RENDER_MODES} or None, "
                             f"got {render_mode!r}")
        if robot_uids != "none":
            raise ValueError(f"robot_uids: drivesim envs have no robot, got {robot_uids!r}")
        if abs(self.vehicle_cfg.dt - 1.0 / CONTROL_FREQ) > 1e-9:
            raise ValueError(f"vehicle.dt: must be {1.0 / CONTROL_FREQ} (control runs at {CONTROL_FREQ} Hz)")
        if torch_threads is not None:
            # Two cores: torch's intra-op threads fight the renderer (DESIGN.md §2: 47 ms vs 56–156 ms).
            torch.set_num_threads(torch_threads)
        # seconds spent, summed over steps (drivesim-bench env reads them): waiting for pictures,
        # submitting frames, LiDAR sampling, the whole observation, and the town tasks' traffic / metrics
        self.timing = {"render_s": 0.0, "submit_s": 0.0, "lidar_s": 0.0, "sense_s": 0.0, "traffic_s": 0.0,
                       "metrics_s": 0.0, "num_obs": 0}
        self._noise_gen: torch.Generator | None = None
        self._reset_seeded = False
        self._route: torch.Tensor | None = None
        self._route_idx: torch.Tensor | None = None
        self._lidar: LidarSampler | None = None
        self._capture_pending = False
        self._unsubmitted: list[str] = []
        self._stepped_state: torch.Tensor | None = None
        self._lidar_draws: LidarDraws | None = None
        kwargs.setdefault("obs_mode", "sensor_data")
        super().__init__(*args, robot_uids="none", **kwargs)
        self.single_action_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
        self._orig_single_action_space = copy.deepcopy(self.single_action_space)
        self.action_space = batch_space(self.single_action_space, self.num_envs)

    # ------------------------------------------------------------------ ManiSkill plumbing
    @property
    def _default_sim_config(self) -> SimConfig:
        # Everything moves kinematically, so one PhysX step per control step is enough;
        # sub-scenes (GPU sim) sit 1 km apart because towns span hundreds of metres.
        return SimConfig(sim_freq=CONTROL_FREQ, control_freq=CONTROL_FREQ, spacing=1000.0)

    @property
    def control_mode(self) -> None:
        return None

    def _load_agent(self, options: dict, *args: Any, **kwargs: Any) -> None:
        self.agent = None

    def _get_obs_agent(self) -> dict:
        return {}

    def get_state_dict(self) -> dict:
        state = self.scene.get_sim_state()
        state["vehicle"] = self.vehicle.state.clone()
        return state

    def set_state_dict(self, state: dict, env_idx: torch.Tensor | None = None) -> None:
        state = dict(state)
        vehicle = state.pop("vehicle", None)
        super().set_state_dict(state, env_idx)
        if vehicle is not None:
            vehicle = torch.as_tensor(vehicle, device=self.device, dtype=torch.float32).reshape(-1, STATE_DIM)
            if env_idx is None:
                self.vehicle.state[:] = vehicle
            else:  # ManiSkill passes one row per reset env; accept full-batch rows too
                self.vehicle.state[env_idx] = vehicle if len(vehicle) == len(env_idx) else vehicle[env_idx]

    def set_state(self, state: torch.Tensor, env_idx: torch.Tensor | None = None) -> None:
        """Inverse of ``get_state``: 13 values per actor ([pos, quat, lin_vel, ang_vel], the
        order of ``get_state_dict``) then the vehicle state. ManiSkill's own version expects
        articulations, which a robot-less scene has none of."""
        state = torch.as_tensor(state, device=self.device)
        actors, start = {}, 0
        for actor_id in self._init_raw_state["actors"]:
            actors[actor_id] = state[:, start:start + 13]
            start += 13
        self.set_state_dict({"actors": actors, "vehicle": state[:, start:start + STATE_DIM]}, env_idx)

    # ------------------------------------------------------------------ scene building
    def _load_scene(self, options: dict) -> None:
        self._build_world()
        self._build_ego()
        self.vehicle = VehicleModel(self.vehicle_cfg, self.num_envs, self.device)
        if self.sensor_cfg.lidar.enabled:
            self._lidar = LidarSampler(self.sensor_cfg.lidar, self.device)

    def _build_world(self) -> None:
        """Build the static world into ``self.scene``. Override to load a town. The default
        is a flat ground (a 12-triangle box top at z = 0) plus ``world.boxes``."""
        cfg = self.world_cfg
        if cfg.ground:
            b = self.scene.create_actor_builder()
            e = cfg.ground_half_extent
            b.add_box_visual(half_size=[e, e, 0.05], material=sapien.render.RenderMaterial(
                base_color=[*cfg.ground_color, 1.0], roughness=0.9))
            b.initial_pose = sapien.Pose(p=[0, 0, -0.05])
            b.build_static(name="ground")
        for i, box in enumerate(cfg.box_specs):
            b = self.scene.create_actor_builder()
            color = list(box.color) + [1.0] * (4 - len(box.color))
            b.add_box_visual(half_size=list(box.half_size),
                             material=sapien.render.RenderMaterial(base_color=color))
            b.add_box_collision(half_size=list(box.half_size))
            pose = sapien.Pose(p=list(box.center))
            pose.set_rpy([0.0, 0.0, math.radians(box.yaw_deg)])
            b.initial_pose = pose
            b.build_static(name=f"box_{i}")

    def _build_ego(self) -> None:
        v = self.vehicle_cfg
        centre = [v.length / 2 - v.rear_overhang, 0.0, v.height / 2]
        half = [v.length / 2, v.width / 2, v.height / 2]
        # Sensor mount: kinematic, collision box for contact queries, no visual.
        b = self.scene.create_actor_builder()
        b.add_box_collision(pose=sapien.Pose(p=centre), half_size=half)
        b.initial_pose = sapien.Pose()
        self.ego = b.build_kinematic(name="ego")
        # Visible body: a separate visual-only actor so it can be hidden from the sensors
        # (ManiSkill only hides actors without collision shapes; on the GPU hiding moves
        # the actor away, which must not move the mounted cameras).
        b = self.scene.create_actor_builder()
        lower = (0.2 * v.height, 0.65 * v.height)  # wheels' clearance up to the belt line
        b.add_box_visual(pose=sapien.Pose(p=[centre[0], 0.0, sum(lower) / 2]),
                         half_size=[v.length / 2, v.width / 2, (lower[1] - lower[0]) / 2],
                         material=sapien.render.RenderMaterial(base_color=[0.1, 0.3, 0.8, 1.0]))
        b.add_box_visual(pose=sapien.Pose(p=[centre[0] - 0.1 * v.length, 0.0, (lower[1] + v.height) / 2]),
                         half_size=[v.length * 0.25, v.width * 0.45, (v.height - lower[1]) / 2],
                         material=sapien.render.RenderMaterial(base_color=[0.15, 0.15, 0.2, 1.0]))
        b.initial_pose = sapien.Pose()
        self.ego_body = b.build_kinematic(name="ego_body")
        self._hidden_objects.append(self.ego_body)

    @property
    def _default_sensor_configs(self) -> list[CameraConfig]:
        s = self.sensor_cfg
        cams: list[CameraConfig] = []
        if s.rgb.enabled:
            r = s.rgb
            cams.append(CameraConfig("front", _mount_pose(r.mount_xyz, r.mount_rpy_deg), r.width, r.height,
                                     fov=math.radians(r.fov_deg), near=r.near, far=r.far, mount=self.ego,
                                     shader_config=rgbd_shader_config()))
        if s.depth.enabled and not s.depth_shares_rgb_camera:
            d = s.depth
            cams.append(CameraConfig("front_depth", _mount_pose(d.mount_xyz, d.mount_rpy_deg), d.width,
                                     d.height, fov=math.radians(d.fov_deg), near=d.near, far=d.far,
                                     mount=self.ego, shader_config=depth_shader_config()))
        if s.lidar.enabled:
            g = self._lidar.geometry
            intrinsic = g.intrinsic().numpy()
            for k, yaw in enumerate(g.yaws):
                cams.append(CameraConfig(f"lidar_{k}", _mount_pose(s.lidar.mount_xyz, (0, 0, math.degrees(yaw))),
                                         g.width, g.height, intrinsic=intrinsic, near=0.05,
                                         far=s.lidar.range_m * 1.5, mount=self.ego,
                                         shader_config=ring_shader_config()))
        return cams

    @property
    def _default_human_render_camera_configs(self) -> CameraConfig:
        c = self.chase_cfg
        return CameraConfig("render_camera", _mount_pose(c.mount_xyz, c.mount_rpy_deg), c.width, c.height,
                            fov=math.radians(c.fov_deg), near=0.1, far=500.0, mount=self.ego,
                            shader_pack="minimal")

    def _setup_sensors(self, options: dict) -> None:
        with camera_setup_scope():
            super()._setup_sensors(options)

    # ------------------------------------------------------------------ episode hooks
    def _sample_start_poses(self, env_idx: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Start (xy (b, 2), yaw (b,)) of the ego in envs ``env_idx``. Override for towns."""
        b = len(env_idx)
        return torch.zeros((b, 2), device=self.device), torch.zeros(b, device=self.device)

    def _sample_routes(self, env_idx: torch.Tensor, start_xy: torch.Tensor,
                       start_yaw: torch.Tensor) -> Sequence[np.ndarray] | torch.Tensor:
        """Route polylines (world xy) for envs ``env_idx``: a list of (M_i, 2) arrays or a
        (b, M, 2) tensor, any vertex spacing (resampled to ``state.waypoint_spacing_m``).
        Default: 500 m straight ahead."""
        heading = torch.stack([torch.cos(start_yaw), torch.sin(start_yaw)], -1)
        ends = start_xy + 500.0 * heading
        return torch.stack([start_xy, ends], dim=1)

    def reset(self, seed: Any = None, options: dict | None = None):
        self._reset_seeded = seed is not None
        with torch.no_grad():
            return super().reset(seed=seed, options=options)

    def _initialize_episode(self, env_idx: torch.Tensor, options: dict) -> None:
        xy, yaw = self._sample_start_poses(env_idx)
        self.vehicle.reset(env_idx, xy, yaw)
        self._set_routes(env_idx, self._sample_routes(env_idx, xy, yaw))
        if not hasattr(self, "_num_clipped") or self._num_clipped.shape[0] != self.num_envs:
            self._num_clipped = torch.zeros(self.num_envs, dtype=torch.int32, device=self.device)
            self._last_clipped = torch.zeros(self.num_envs, dtype=torch.bool, device=self.device)
        self._num_clipped[env_idx] = 0
        self._last_clipped[env_idx] = False
        if self._noise_gen is None or (self._reset_seeded and len(env_idx) == self.num_envs):
            # Sensor noise is reproducible from reset(seed); partial resets continue the stream.
            self._noise_gen = torch.Generator(device=self.device)
            self._noise_gen.manual_seed(int(self._episode_seed[0]) if self._episode_seed is not None else 0)
        self._apply_vehicle_pose()

    def _set_routes(self, env_idx: torch.Tensor, routes: Sequence[np.ndarray] | torch.Tensor) -> None:
        spacing = self.sensor_cfg.state.waypoint_spacing_m
        if isinstance(routes, torch.Tensor):
            routes = routes.detach().cpu().numpy()
        dense = [resample_polyline(r, spacing) for r in routes]
        if len(dense) != len(env_idx) or any(len(d) == 0 for d in dense):
            raise ValueError(f"_sample_routes must return {len(env_idx)} non-empty routes")
        m = max(len(d) for d in dense)
        if self._route is None:
            self._route = torch.zeros((self.num_envs, m, 2), dtype=torch.float32, device=self.device)
        elif m > self._route.shape[1]:  # grow the buffer, padding old routes with their end
            pad = self._route[:, -1:].expand(-1, m - self._route.shape[1], -1)
            self._route = torch.cat([self._route, pad], dim=1)
        m = self._route.shape[1]
        padded = np.stack([np.concatenate([d, np.repeat(d[-1:], m - len(d), 0)]) for d in dense])
        self._route[env_idx] = torch.as_tensor(padded, dtype=torch.float32, device=self.device)
        if self._route_idx is None:
            self._route_idx = torch.zeros(self.num_envs, dtype=torch.long, device=self.device)
        self._route_idx[env_idx] = 0

    def _apply_vehicle_pose(self) -> None:
        s = self.vehicle.state
        if not self.gpu_sim_enabled:
            # CPU sim holds one env: a SAPIEN pose from plain floats (ManiSkill's batched Pose path
            # costs ~10x more for one pose); the sensors are mounted on the ego and follow it
            x, y, yaw = s[0, :3].tolist()
            pose = sapien.Pose([x, y, 0.0], [math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)])
            self.ego._objs[0].pose = pose
            self.ego_body._objs[0].pose = pose
            return
        p = torch.zeros((self.num_envs, 3), device=self.device)
        p[:, :2] = s[:, :2]
        pose = Pose.create_from_pq(p=p, q=yaw_to_quat(s[:, 2]))
        self.ego.set_pose(pose)
        if not (self.gpu_sim_enabled and self.ego_body.hidden):
            self.ego_body.set_pose(pose)
        else:  # hidden on GPU = parked far away; show_visual restores this pose
            self.ego_body.before_hide_pose = pose.raw_pose.clone()

    # ------------------------------------------------------------------ stepping
    def _prepare_action(self, action: Any) -> torch.Tensor:
        """Validate (finite, shape) and clip an action to [-1, 1] (the clipping is recorded by
        :meth:`_count_clipping`)."""
        if action is None:
            raise ValueError("action: None is not a valid drivesim action")
        try:
            a = torch.as_tensor(np.asarray(action, dtype=np.float32) if not isinstance(action, torch.Tensor)
                                else action, dtype=torch.float32).to(self.device)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"action: not a numeric array ({exc})") from None
        if a.shape == (2,):
            a = a.unsqueeze(0).expand(self.num_envs, 2) if self.num_envs == 1 else a
        if a.shape != (self.num_envs, 2):
            raise ValueError(f"action: expected shape ({self.num_envs}, 2) or (2,), got {tuple(a.shape)}")
        if not torch.isfinite(a).all():
            raise ValueError(f"action: contains NaN or inf: {a.tolist()}")
        self._unclipped_action = a  # clipping is counted while the frame renders (_count_clipping)
        return a.clamp(-1.0, 1.0)

    def _count_clipping(self) -> None:
        clipped = (self._unclipped_action.abs() > 1.0).any(dim=1)
        self._last_clipped = clipped
        self._num_clipped += clipped.to(torch.int32)

    def step(self, action: Any):
        """ManiSkill's ``BaseEnv.step`` with the reward computed before the observation: the
        sensor frame is submitted inside :meth:`_step_action`, and everything that does not
        need its pictures (metrics, info, reward, state vector) runs while it renders. So
        ``compute_dense_reward`` is called with ``obs=None``: rewards come from the simulator
        state, never from sensor pictures."""
        # Nothing in an env step is differentiated: without grad mode every one of the step's
        # few hundred small torch ops dispatches faster (~18 % of a sensor-less step)
        with torch.no_grad():
            action = self._step_action(self._prepare_action(action))
            self._elapsed_steps += 1
            info = self.get_info()
            reward = self.get_reward(obs=None, action=action, info=info)
            obs = self._flatten_raw_obs(self.get_obs(info, unflattened=True))
            terminated = torch.zeros(self.num_envs, dtype=torch.bool, device=self.device)
            for key in ("success", "fail"):
                if key in info:
                    terminated = terminated | info[key]
            self._last_obs = obs
            return obs, reward, terminated, torch.zeros(self.num_envs, dtype=torch.bool, device=self.device), info

    def _step_action(self, action: torch.Tensor) -> torch.Tensor:
        """Move the car, submit the sensor frame, then compute the state observation and draw the
        LiDAR's random numbers while it renders."""
        self._before_control_step()
        self.vehicle.step(action)
        self._apply_vehicle_pose()
        if self.gpu_sim_enabled:
            self.scene._gpu_apply_all()
        for _ in range(self._sim_steps_per_control):
            self._before_simulation_step()
            # Every body is static or kinematic and posed directly, so PhysX has nothing to
            # integrate; the CPU step is skipped (~0.1 ms), the GPU one keeps the buffers in sync.
            if self.gpu_sim_enabled:
                self.scene.step()
            self._after_simulation_step()
        self._after_control_step()
        if self.gpu_sim_enabled:
            self.scene._gpu_fetch_all()
        self._start_sensor_capture()
        self._count_clipping()
        if self.sensor_cfg.state.enabled:
            self._stepped_state = self._state_vector()
        if self._lidar is not None:
            self._lidar_draws = self._lidar.draw(self.num_envs, self._noise_gen)
        return action

    def evaluate(self) -> dict:
        s = self.vehicle.state
        return {
            "action_clipped": self._last_clipped.clone(),
            "num_clipped_actions": self._num_clipped.clone(),
            "speed": s[:, SPEED].clone(),
            "steer": s[:, STEER].clone(),
            "accel": s[:, ACCEL].clone(),
        }

    def compute_dense_reward(self, obs: Any, action: torch.Tensor, info: dict) -> torch.Tensor:
        return torch.zeros(self.num_envs, device=self.device)

    def compute_normalized_dense_reward(self, obs: Any, action: torch.Tensor, info: dict) -> torch.Tensor:
        return self.compute_dense_reward(obs, action, info)

    # ------------------------------------------------------------------ observations
    def _flatten_raw_obs(self, obs: Any) -> Any:
        return obs

    def get_obs(self, info: dict | None = None, unflattened: bool = False) -> dict[str, torch.Tensor]:
        """Capture the enabled sensors: {'rgb', 'depth', 'lidar', 'state'} batched tensors."""
        s = self.sensor_cfg
        t0 = time.perf_counter()
        self._take_submitted_frame()
        lidar, wait = None, 0.0
        if s.lidar.enabled:
            t_w = time.perf_counter()
            ring_pics = self._collect_pictures(self._ring_names)
            self._submit_cameras()  # the forward cameras render while the LiDAR is sampled
            t_l = time.perf_counter()
            g = self._lidar.geometry  # (H, W) pictures on the CPU, (B, H, W, 1) from ManiSkill's GPU path
            ring = torch.stack([ring_pics[n]["InverseDepthMap"].reshape(-1, g.height, g.width)
                                for n in self._ring_names], 1)
            draws, self._lidar_draws = self._lidar_draws, None  # drawn while the frame rendered (a step)
            lidar = self._lidar(ring.to(self.device), self._noise_gen, draws).points
            wait += t_l - t_w
            self.timing["lidar_s"] += time.perf_counter() - t_l
        t_w = time.perf_counter()
        self._submit_cameras()  # a no-op when the LiDAR branch submitted them
        pics = self._collect_pictures(self._camera_names)
        wait += time.perf_counter() - t_w
        obs: dict[str, torch.Tensor] = {}
        if s.rgb.enabled:
            obs["rgb"] = pics["front"]["Color"][..., :3].to(self.device)
        if s.depth.enabled:  # metres from the shader; pixels without a surface read the far plane
            name = "front" if s.depth_shares_rgb_camera else "front_depth"
            depth = pics[name]["DepthMap"].to(self.device)
            obs["depth"] = depth.reshape(depth.shape[0], s.depth.height, s.depth.width).clamp_max(s.depth.far)
        if lidar is not None:
            obs["lidar"] = lidar
        if s.state.enabled:  # computed during rendering by _step_action, else (reset) now
            obs["state"] = self._stepped_state if self._stepped_state is not None else self._state_vector()
            self._stepped_state = None
        self.timing["render_s"] += wait
        self.timing["sense_s"] += time.perf_counter() - t0
        self.timing["num_obs"] += 1
        return obs

    @cached_property
    def _ring_names(self) -> list[str]:
        return [n for n in self._sensors if n.startswith("lidar_")]

    @cached_property
    def _camera_names(self) -> list[str]:
        return [n for n in self._sensors if not n.startswith("lidar_")]

    def _start_sensor_capture(self) -> None:
        """Submit this step's frame: the LiDAR ring's cameras, or every camera when there is no
        LiDAR. SAPIEN renders asynchronously (lavapipe on the CPU cores), so work done before
        fetching the pictures overlaps with rendering. SAPIEN reads a picture back with a copy
        on the one Vulkan queue, behind every render submitted before it, so the other cameras
        are submitted once the ring's pictures are in (:meth:`_submit_cameras`): sampling the
        LiDAR then overlaps their rendering."""
        if not self._sensors or self._capture_pending:
            return
        t0 = time.perf_counter()
        for obj in self._hidden_objects:
            obj.hide_visual()
        self.scene.update_render(update_sensors=True, update_human_render_cameras=False)
        self._unsubmitted = list(self._camera_names) if self._ring_names else []
        for name in self._ring_names or self._camera_names:
            self._sensors[name].capture()
        self._capture_pending = True
        self.timing["submit_s"] += time.perf_counter() - t0

    def _submit_cameras(self) -> None:
        """Submit the cameras of this step's frame that :meth:`_start_sensor_capture` left out."""
        t0 = time.perf_counter()
        for name in self._unsubmitted:
            self._sensors[name].capture()
        self._unsubmitted = []
        self.timing["submit_s"] += time.perf_counter() - t0

    def _take_submitted_frame(self) -> None:
        """Make sure this step's frame is submitted and mark it consumed (its pictures are fetched next)."""
        self._start_sensor_capture()
        self._capture_pending = False

    def _collect_pictures(self, names: Sequence[str]) -> dict[str, dict[str, torch.Tensor]]:
        """Wait for the submitted frames of cameras ``names``; raw pictures by camera and texture."""
        out = {}
        direct = not self.gpu_sim_enabled and self.scene.backend.render_backend != "sapien_cuda"
        for name in names:
            cam = self._sensors[name]
            textures = list(cam.config.shader_config.texture_names)
            if direct:
                # CPU rendering: SAPIEN hands out a fresh numpy array per picture; wrap it
                # instead of ManiSkill's copying torch.tensor (~1.6 MB per 320x320 float image)
                sub = cam.camera._render_cameras[0]
                out[name] = {t: torch.from_numpy(sub.get_picture(t))[None] for t in textures}
            else:
                out[name] = dict(zip(textures, cam.camera.get_picture(textures)))
        return out

    def _render_sensors(self) -> dict[str, dict[str, torch.Tensor]]:
        """Render every sensor camera once (or collect the frame already submitted by
        `_start_sensor_capture`); raw pictures by camera and texture name."""
        if not self._sensors:
            return {}
        self._take_submitted_frame()
        self._submit_cameras()
        return self._collect_pictures(list(self._sensors))

    def _state_vector(self) -> torch.Tensor:
        s = self.vehicle.state
        k = self.sensor_cfg.state.num_waypoints
        parts = [s[:, SPEED:SPEED + 1], s[:, STEER:STEER + 1], s[:, ACCEL:ACCEL + 1]]
        if k > 0:
            parts.append(self._next_waypoints_ego(k).reshape(self.num_envs, 2 * k))
        return torch.cat(parts, dim=1)

    def _next_waypoints_ego(self, k: int, window: int = 32) -> torch.Tensor:
        """The ``k`` route points after the ego's progress point, (B, k, 2) in the ego frame.
        Progress only moves forward, searched in a ``window`` of points ahead, so a route
        that loops back near itself is not short-cut."""
        route = self._route
        m = route.shape[1]
        xy = self.vehicle.state[:, :2]
        ahead = (self._route_idx.unsqueeze(1) + torch.arange(window, device=self.device)).clamp(max=m - 1)
        cand = route.gather(1, ahead.unsqueeze(-1).expand(-1, -1, 2))
        nearest = (cand - xy.unsqueeze(1)).norm(dim=-1).argmin(dim=1)
        self._route_idx = ahead.gather(1, nearest.unsqueeze(1)).squeeze(1)
        idx = (self._route_idx.unsqueeze(1) + 1 + torch.arange(k, device=self.device)).clamp(max=m - 1)
        pts = route.gather(1, idx.unsqueeze(-1).expand(-1, -1, 2)) - xy.unsqueeze(1)
        yaw = self.vehicle.state[:, 2:3]
        c, sn = torch.cos(yaw), torch.sin(yaw)
        return torch.stack([c * pts[..., 0] + sn * pts[..., 1], -sn * pts[..., 0] + c * pts[..., 1]], -1)

    @cached_property
    def single_observation_space(self) -> gym.spaces.Dict:
        s = self.sensor_cfg
        spaces: dict[str, gym.Space] = {}
        if s.rgb.enabled:
            spaces["rgb"] = gym.spaces.Box(0, 255, (s.rgb.height, s.rgb.width, 3), np.uint8)
        if s.depth.enabled:
            spaces["depth"] = gym.spaces.Box(0.0, np.inf, (s.depth.height, s.depth.width), np.float32)
        if s.lidar.enabled:
            spaces["lidar"] = gym.spaces.Box(-np.inf, np.inf, (s.lidar.num_points, 3), np.float32)
        if s.state.enabled:
            spaces["state"] = gym.spaces.Box(-np.inf, np.inf, (s.state.dim,), np.float32)
        return gym.spaces.Dict(spaces)

    @cached_property
    def observation_space(self) -> gym.spaces.Dict:
        return batch_space(self.single_observation_space, n=self.num_envs)


@dataclass
class ChaseCameraConfig:
    """The ``render_mode="rgb_array"`` camera behind the car (ego frame mount)."""

    width: int = 512
    height: int = 384
    fov_deg: float = 60.0
    mount_xyz: tuple[float, float, float] = (-6.0, 0.0, 3.0)
    mount_rpy_deg: tuple[float, float, float] = (0.0, 12.0, 0.0)

    def validate(self, prefix: str) -> None:
        require(self.width > 0, f"{prefix}.width", f"must be > 0, got {self.width}")
        require(self.height > 0, f"{prefix}.height", f"must be > 0, got {self.height}")
        require(0.0 < self.fov_deg < 180.0, f"{prefix}.fov_deg", f"must be in (0, 180), got {self.fov_deg}")
