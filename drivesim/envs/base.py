"""DriveSimBaseEnv: a robot-less ManiSkill3 env with a kinematic ego car and its sensors."""
from __future__ import annotations

import copy
import math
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

from drivesim import maniskill_adapter as ms
from drivesim.envs.actions import ActionGate
from drivesim.envs.appearance import WorldAppearance
from drivesim.envs.kwargs import CONTROL_FREQ, check_maniskill_kwargs
from drivesim.envs.world import ChaseCameraConfig, WorldConfig, build_ego, build_flat_world
from drivesim.roads.geometry import yaw_to_quat
from drivesim.roads.route_tracker import RouteTracker
from drivesim.sensors.base import mount_pose
from drivesim.sensors.rig import SensorRig
from drivesim.sensors.shader_packs import camera_setup_scope
from drivesim.sensors.suite import SensorSuiteConfig
from drivesim.world.vehicle import ACCEL, SPEED, STATE_DIM, STEER, VehicleConfig, VehicleModel
from drivesim.world.weather import WeatherState
from scenes.configtools import from_dict


class DriveSimBaseEnv(BaseEnv):
    """Drive an ego car with RGB / depth / LiDAR / state sensors (the base of all tasks).

    **Description**: a kinematic bicycle-model car (``vehicle`` config) in a static world
    built by :meth:`_build_world` (default: flat ground plus ``world.boxes``). Action
    ``[steer, pedal]`` in [-1, 1]²; out-of-range actions are clipped and counted, NaN/inf
    raise ``ValueError``. Control at 20 Hz. The sensors are a :class:`SensorRig`.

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
    weather_state: WeatherState | None = None
    """this episode's time of day and weather (``world.weather``; None when it is off)"""

    def __init__(self, *args: Any, sensors: Mapping[str, Any] | SensorSuiteConfig | None = None,
                 vehicle: Mapping[str, Any] | VehicleConfig | None = None, world: Mapping[str, Any] | None = None,
                 chase_camera: Mapping[str, Any] | None = None, torch_threads: int | None = 1,
                 robot_uids: str = "none", **kwargs: Any):
        # All config validation happens here, before ManiSkill builds any scene.
        self.sensor_cfg = SensorSuiteConfig.from_dict(sensors)
        self.vehicle_cfg = VehicleConfig.from_dict(vehicle)
        self.world_cfg = from_dict(WorldConfig, world, "world")
        self.chase_cfg = from_dict(ChaseCameraConfig, chase_camera, "chase_camera")
        check_maniskill_kwargs(kwargs, robot_uids, self.SUPPORTED_RENDER_MODES, self.vehicle_cfg)
        if torch_threads is not None:
            # with two cores, torch's intra-op threads fight the renderer's (docs/architecture.md)
            torch.set_num_threads(torch_threads)
        self._reset_seeded = False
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
        order of ``get_state_dict``) then the vehicle state."""
        state = torch.as_tensor(state, device=self.device)
        actor_ids = ms.initial_actor_ids(self)
        actors = {actor_id: state[:, 13 * k:13 * k + 13] for k, actor_id in enumerate(actor_ids)}
        start = 13 * len(actor_ids)
        self.set_state_dict({"actors": actors, "vehicle": state[:, start:start + STATE_DIM]}, env_idx)

    # ------------------------------------------------------------------ scene building
    def _load_scene(self, options: dict) -> None:
        self._build_world()
        self.ego, self.ego_body = build_ego(self.scene, self.vehicle_cfg)
        self.appearance = WorldAppearance(self.world_cfg)
        self.appearance.build(self.ego, self.vehicle_cfg)
        self._hidden_objects.append(self.ego_body)
        self.vehicle = VehicleModel(self.vehicle_cfg, self.num_envs, self.device)
        self.actions = ActionGate(self.num_envs, self.device)
        state_cfg = self.sensor_cfg.state
        self.route = RouteTracker(self.num_envs, self.device, state_cfg.waypoint_spacing_m,
                                  plan_spacing=state_cfg.target_spacing_m)
        self.sensor_rig = SensorRig(self.sensor_cfg, self.device)
        self.timing = self.sensor_rig.timing  # the tasks add their phases (drivesim-bench env reads it)

    def _build_world(self) -> None:
        """Build the static world into ``self.scene``. Override to load a town. The default
        is a flat ground plus ``world.boxes``."""
        build_flat_world(self.scene, self.world_cfg)

    @property
    def _default_sensor_configs(self) -> list[CameraConfig]:
        return self.sensor_rig.camera_configs(self.ego)

    @property
    def _default_human_render_camera_configs(self) -> CameraConfig:
        c = self.chase_cfg
        return CameraConfig("render_camera", mount_pose(c.mount_xyz, c.mount_rpy_deg), c.width, c.height,
                            fov=math.radians(c.fov_deg), near=0.1, far=500.0, mount=self.ego,
                            shader_pack="minimal")

    def _setup_sensors(self, options: dict) -> None:
        with camera_setup_scope():
            super()._setup_sensors(options)
        direct = not self.gpu_sim_enabled and self.scene.backend.render_backend != "sapien_cuda"
        self.sensor_rig.attach(self._sensors, self._prepare_frame, direct_read=direct)

    def _prepare_frame(self) -> None:
        for obj in self._hidden_objects:
            obj.hide_visual()
        self.scene.update_render(update_sensors=True, update_human_render_cameras=False)

    # ------------------------------------------------------------------ episode hooks
    def _sample_start_poses(self, env_idx: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Start (xy (b, 2), yaw (b,)) of the ego in envs ``env_idx``. Override for towns."""
        b = len(env_idx)
        return torch.zeros((b, 2), device=self.device), torch.zeros(b, device=self.device)

    def _sample_routes(self, env_idx: torch.Tensor, start_xy: torch.Tensor,
                       start_yaw: torch.Tensor) -> Sequence[Any] | torch.Tensor:
        """Routes for envs ``env_idx`` (see :meth:`RouteTracker.set_routes`: scenes routes, (M_i, 2)
        polylines or a (b, M, 2) tensor, any vertex spacing). Default: 500 m straight ahead."""
        heading = torch.stack([torch.cos(start_yaw), torch.sin(start_yaw)], -1)
        return torch.stack([start_xy, start_xy + 500.0 * heading], dim=1)

    def reset(self, seed: Any = None, options: dict | None = None):
        self._reset_seeded = seed is not None
        with torch.no_grad():
            return super().reset(seed=seed, options=options)

    def _initialize_episode(self, env_idx: torch.Tensor, options: dict) -> None:
        xy, yaw = self._sample_start_poses(env_idx)
        self.vehicle.reset(env_idx, xy, yaw)
        self.route.set_routes(env_idx, self._sample_routes(env_idx, xy, yaw))
        self.actions.reset(env_idx)
        if self.sensor_rig.noise_gen is None or (self._reset_seeded and len(env_idx) == self.num_envs):
            # Sensor noise is reproducible from reset(seed); partial resets continue the stream.
            self.sensor_rig.reseed(int(self._episode_seed[0]) if self._episode_seed is not None else 0)
        self._apply_vehicle_pose()
        self._randomize_world(env_idx)

    def _randomize_world(self, env_idx: torch.Tensor) -> None:
        """The world's look (`WorldAppearance`) from the first reset env's episode seed."""
        seed = int(np.atleast_1d(self._episode_seed)[int(env_idx[0])]) if self._episode_seed is not None else 0
        self.weather_state = self.appearance.reset(self.scene, seed, self._world_salt())

    def _world_salt(self) -> int:
        """What besides the episode seed the world's look is drawn from (a town env: its town)."""
        return 0

    def _apply_vehicle_pose(self) -> None:
        s = self.vehicle.state
        if not self.gpu_sim_enabled:
            # one env: a SAPIEN pose from plain floats; the sensors are mounted on the ego and follow it
            x, y, yaw = s[0, :3].tolist()
            pose = sapien.Pose([x, y, 0.0], [math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)])
            ms.set_cpu_pose(self.ego, pose)
            ms.set_cpu_pose(self.ego_body, pose)
            return
        p = torch.zeros((self.num_envs, 3), device=self.device)
        p[:, :2] = s[:, :2]
        pose = Pose.create_from_pq(p=p, q=yaw_to_quat(s[:, 2]))
        self.ego.set_pose(pose)
        if not self.ego_body.hidden:
            self.ego_body.set_pose(pose)
        else:  # hidden on GPU = parked far away; show_visual restores this pose
            self.ego_body.before_hide_pose = pose.raw_pose.clone()

    # ------------------------------------------------------------------ stepping
    def step(self, action: Any):
        """ManiSkill's ``BaseEnv.step`` with the reward computed before the observation: the
        sensor frame is submitted inside :meth:`_step_action`, and everything that does not
        need its pictures (metrics, info, reward, state vector) runs while it renders. So
        ``compute_dense_reward`` is called with ``obs=None``: rewards come from the simulator
        state, never from sensor pictures."""
        # Nothing in an env step is differentiated; without grad mode its many small torch ops dispatch faster
        with torch.no_grad():
            action = self._step_action(self.actions(action))
            ms.count_elapsed_step(self)
            info = self.get_info()
            reward = self.get_reward(obs=None, action=action, info=info)
            obs = self.get_obs(info)
            terminated = torch.zeros(self.num_envs, dtype=torch.bool, device=self.device)
            for key in ("success", "fail"):
                if key in info:
                    terminated = terminated | info[key]
            self._last_obs = obs
            return obs, reward, terminated, torch.zeros(self.num_envs, dtype=torch.bool, device=self.device), info

    def _step_action(self, action: torch.Tensor) -> torch.Tensor:
        """Move the car, submit the sensor frame, then do the sensors' picture-free work while it renders."""
        self._before_control_step()
        self.vehicle.step(action)
        self._apply_vehicle_pose()
        if self.gpu_sim_enabled:
            ms.gpu_apply_all(self.scene)
        for _ in range(self._sim_steps_per_control):
            self._before_simulation_step()
            # Every body is static or kinematic and posed directly, so PhysX has nothing to
            # integrate: the CPU step is skipped, the GPU one keeps the buffers in sync.
            if self.gpu_sim_enabled:
                self.scene.step()
            self._after_simulation_step()
        self._after_control_step()
        if self.gpu_sim_enabled:
            ms.gpu_fetch_all(self.scene)
        self.sensor_rig.submit_frame()
        self.actions.count_clipping()
        self.sensor_rig.during_render(self)
        return action

    def evaluate(self) -> dict:
        s = self.vehicle.state
        return {"action_clipped": self.actions.clipped.clone(), "num_clipped_actions": self.actions.num_clipped.clone(),
                "speed": s[:, SPEED].clone(), "steer": s[:, STEER].clone(), "accel": s[:, ACCEL].clone()}

    def compute_dense_reward(self, obs: Any, action: torch.Tensor, info: dict) -> torch.Tensor:
        return torch.zeros(self.num_envs, device=self.device)

    def compute_normalized_dense_reward(self, obs: Any, action: torch.Tensor, info: dict) -> torch.Tensor:
        return self.compute_dense_reward(obs, action, info)

    # ------------------------------------------------------------------ observations
    def _flatten_raw_obs(self, obs: Any) -> Any:
        return obs

    def get_obs(self, info: dict | None = None, unflattened: bool = False) -> dict[str, torch.Tensor]:
        """Read the enabled sensors: {'rgb', 'depth', 'lidar', 'state'} batched tensors."""
        return self.sensor_rig.observe(self)

    @cached_property
    def single_observation_space(self) -> gym.spaces.Dict:
        return self.sensor_rig.single_observation_space

    @cached_property
    def observation_space(self) -> gym.spaces.Dict:
        return batch_space(self.single_observation_space, n=self.num_envs)
