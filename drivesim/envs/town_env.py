"""DriveSimTownEnv: the base env placed in a procedural town, with traffic and driving metrics.

Tasks (LaneKeep, Follow) subclass it and define the reward terms and task-specific resets.
Everything per step is batched torch over ``num_envs``.
"""
from __future__ import annotations

import math
import time
import zlib
from typing import Any, Mapping

import numpy as np
import sapien
import torch
from mani_skill.sensors.camera import CameraConfig
from mani_skill.utils.structs import Pose

from drivesim import maniskill_adapter as ms
from drivesim.envs.ahead import vehicle_ahead_on_route
from drivesim.envs.base import DriveSimBaseEnv
from drivesim.envs.features import LightsFeature, world_features
from drivesim.envs.town_pool import TownPoolMixin
from drivesim.roads.geometry import obb_overlap, yaw_to_quat
from drivesim.roads.lane_tensors import LaneLocator, LaneTensors
from drivesim.sensors.shader_packs import rgbd_shader_config
from drivesim.town_builder import build_npc_car, build_town, setup_lighting
from drivesim.world.traffic import Traffic, TrafficConfig
from drivesim.world.vehicle import SPEED, STEER
from scenes import Town
from scenes.configtools import config_error, from_dict
from scenes.scenery import CAR_HALF

# CARLA leaderboard infraction coefficients (driving score = route completion x product).
PENALTY_VEHICLE = 0.60
PENALTY_STATIC = 0.65
HIDDEN_Z = -50.0  # inactive NPCs are parked under the ground, out of every camera's view
ROUTE_WINDOW_BACK, ROUTE_WINDOW_AHEAD = 10.0, 25.0  # m searched around the last route position per step
OFF_ROUTE_DISTANCE = 8.0  # m from the route: on another road (CARLA's route deviation)


class DriveSimTownEnv(TownPoolMixin, DriveSimBaseEnv):
    """Shared base of the town tasks (see their docstrings for description / reward terms).

    Extra kwargs: ``town`` (preset, "random:SEED", YAML path; a list: one drawn per reset), ``start`` (1-4 or "random"),
    ``traffic_density`` (NPC vehicles per km of road lane; overrides ``traffic.density``),
    ``traffic`` (dict of `TrafficConfig` fields), ``rewards`` (dict of reward weights).

    Info keys every step (tensors of shape (B,)): ``route_completion`` [0, 1], ``progress_m``,
    ``collision_vehicle`` / ``collision_static`` (this step), ``num_collisions_vehicle`` /
    ``num_collisions_static`` / ``num_lane_invasions`` (this episode), ``lane_invasion`` (this step),
    ``off_road``, ``off_route`` (more than 8 m from the route: terminates), ``lateral_error`` (m, to the route), ``heading_error`` (rad, to the lane),
    ``speed``, ``driving_score``, ``success``, ``fail``, and ``reward_<term>`` for each reward term.
    With ``world.traffic_lights`` on, also ``traffic_light`` (the colour of the ego's approach,
    `drivesim.world.traffic_lights`), ``stop_line_distance`` (m), ``red_light`` (this step) and
    ``num_red_lights`` (this episode, each a 0.70 factor on the driving score); with
    ``world.pedestrians``, ``collision_pedestrian`` (ends the episode) and
    ``num_collisions_pedestrian`` (0.50 each). Both run as `drivesim.envs.features`.
    """

    DEFAULT_REWARDS: dict[str, float] = {}
    DEFAULT_TRAFFIC_DENSITY = 2.0

    def __init__(self, *args: Any, town: Any = "Town01", start: Any = 1, traffic_density: float | None = None,
                 traffic: Mapping[str, Any] | None = None, rewards: Mapping[str, float] | None = None, **kwargs: Any):
        first_town = self._first_town(town)  # a list: a pool of towns (drivesim.envs.town_pool)
        if not (start == "random" or (isinstance(start, int) and not isinstance(start, bool) and 1 <= start <= 4)):
            raise config_error("start", f"must be 1, 2, 3, 4 or 'random', got {start!r}")
        traffic = dict(traffic or {})
        traffic.setdefault("density", self.DEFAULT_TRAFFIC_DENSITY)
        if traffic_density is not None:
            if isinstance(traffic_density, bool) or not isinstance(traffic_density, (int, float)) or traffic_density < 0:
                raise config_error("traffic_density", f"must be a number >= 0, got {traffic_density!r}")
            traffic["density"] = float(traffic_density)
        self.traffic_cfg = from_dict(TrafficConfig, traffic, "traffic")
        self.reward_weights = dict(self.DEFAULT_REWARDS)
        for key, value in (rewards or {}).items():
            if key not in self.DEFAULT_REWARDS:
                raise config_error(f"rewards.{key}", f"unknown reward term (terms: {', '.join(self.DEFAULT_REWARDS)})")
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise config_error(f"rewards.{key}", f"expected a finite number, got {value!r}")
            self.reward_weights[key] = float(value)
        self.start_choice = start
        self.town: Town = first_town
        super().__init__(*args, **kwargs)

    # ------------------------------------------------------------------ scene
    def _load_lighting(self, options: dict) -> None:
        weather = self.world_cfg.weather
        setup_lighting(self.scene, shadows=weather.shadows, shadow_extent_m=weather.shadow_extent_m)

    def _build_world(self) -> None:
        build_town(self.scene, self.town)
        self.features = world_features(self.world_cfg, self.town)
        for feature in self.features:
            feature.build(self.scene)
        self.lights = next((f.lights for f in self.features if isinstance(f, LightsFeature)), None)
        self.npcs = [build_npc_car(self.scene, k, HIDDEN_Z, headlamps=self.world_cfg.weather.enabled)
                     for k in range(self.traffic_cfg.max_vehicles)]
        self._npc_shown = [True] * len(self.npcs)  # all start hidden by their pose; first update moves them
        self._next_npc_view: dict | None = None

    def _load_scene(self, options: dict) -> None:
        super()._load_scene(options)
        dev = self.device
        self.lane_tensors = LaneTensors(self.town.lanes, dev)
        self.locator = LaneLocator(self.town.lanes, dev)
        self.traffic = Traffic(self.lane_tensors, self.num_envs, self.traffic_cfg, dev)
        self.route.reserve(max(len(s.route.points) for s in self.town.starts) + 1)
        self.timing.update(traffic_s=0.0, metrics_s=0.0)
        obs = self.town.obstacles
        self._obst_c = torch.as_tensor(obs.center[:, :2], dtype=torch.float32, device=dev)
        self._obst_h = torch.as_tensor(obs.half[:, :2], dtype=torch.float32, device=dev)
        self._obst_yaw = torch.as_tensor(obs.yaw, dtype=torch.float32, device=dev)
        self._car_half = torch.tensor(CAR_HALF[:2], dtype=torch.float32, device=dev)
        self._ego_half = torch.tensor([self.vehicle_cfg.length / 2, self.vehicle_cfg.width / 2], device=dev)
        self._offroad_limit = float(self.town.spec.lane_width / 2 + self.town.spec.shoulder_width)
        z = lambda dtype=torch.float32: torch.zeros(self.num_envs, dtype=dtype, device=dev)  # noqa: E731
        self._start_idx = z(torch.long)
        self.m = {k: z() for k in ("progress_m", "lateral_error", "heading_error", "speed_limit")}
        self.m.update({k: z(torch.int32) for k in ("num_collisions_vehicle", "num_collisions_static",
                                                    "num_lane_invasions")})
        self.m.update({k: z(torch.bool) for k in ("collision_vehicle", "collision_static", "off_road",
                                                   "off_route", "lane_invasion", "_over_line")})
        for feature in self.features:
            self.m.update(feature.bind(self))
        self._prev_progress = z()
        self._prev_steer = z()
        self._ego_lane = z(torch.long)
        self._ego_s = z()

    # ------------------------------------------------------------------ episodes
    def _world_salt(self) -> int:
        return zlib.crc32(self.town.name.encode())

    def _sample_start_poses(self, env_idx: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        if self.start_choice == "random":
            picks = torch.as_tensor(self._batched_episode_rng[env_idx.cpu().numpy()].randint(0, 4), dtype=torch.long)
        else:
            picks = torch.full((len(env_idx),), self.start_choice - 1, dtype=torch.long)
        self._start_idx[env_idx] = picks.to(self.device)
        xy = torch.tensor(np.stack([self.town.starts[k].position for k in picks.tolist()]), dtype=torch.float32)
        yaw = torch.tensor([self.town.starts[k].yaw for k in picks.tolist()], dtype=torch.float32)
        return xy.to(self.device), yaw.to(self.device)

    def _sample_routes(self, env_idx: torch.Tensor, start_xy: torch.Tensor, start_yaw: torch.Tensor) -> list:
        return [s.route for s in self._episode_starts(env_idx)]

    def _initialize_episode(self, env_idx: torch.Tensor, options: dict) -> None:
        super()._initialize_episode(env_idx, options)
        for v in self.m.values():
            v[env_idx] = 0
        self._prev_progress[env_idx] = 0.0
        self._prev_steer[env_idx] = 0.0
        starts = self._episode_starts(env_idx)
        # one generator per reset, seeded from the reset envs' episode seeds: reproducible from reset(seed)
        rng = np.random.default_rng([int(x) for x in np.atleast_1d(self._episode_seed)[env_idx.cpu().numpy()]])
        self.traffic.reset(env_idx, rng, np.stack([s.position for s in starts]),
                           avoid_lanes=[s.route.lanes[:2] for s in starts], reserve=self._reserved_npcs(),
                           seed=int(rng.integers(2**31)))
        self._reset_task(env_idx, starts, rng)
        for feature in self.features:
            feature.reset(self, env_idx, rng)
        self._next_npc_view = None  # the traffic was just respawned
        self._apply_npc_poses()
        for feature in self.features:
            feature.show(self)
        self._locate_ego()
        self._update_metrics(first=env_idx)

    def _episode_starts(self, env_idx: torch.Tensor) -> list:
        """The start (pose and route) of each reset env: the town's, chosen by ``_sample_start_poses``."""
        return [self.town.starts[int(self._start_idx[e])] for e in env_idx.tolist()]

    def _reserved_npcs(self) -> int:
        """NPC slots (at the end) kept free of random traffic for the task (Follow's lead car)."""
        return 0

    def _reset_task(self, env_idx: torch.Tensor, starts: list, rng: np.random.Generator) -> None:
        """Task-specific reset after the ego, route and traffic are placed."""

    # ------------------------------------------------------------------ stepping
    def _step_action(self, action: torch.Tensor) -> torch.Tensor:
        self._apply_npc_poses()  # the traffic state advanced at the end of the previous step
        for feature in self.features:
            feature.show(self)
        out = super()._step_action(action)
        # Every pose of this step is set and the frame is rendering: do the bookkeeping meanwhile —
        # the metrics of this frame, then the traffic's next state, which reacts to the ego's pose
        # now (a one-step reaction time) and is shown at the next step, and that state's poses.
        t0 = time.perf_counter()
        self._locate_ego()
        self._update_metrics()
        self._prev_steer = self.vehicle.state[:, STEER].clone()
        t1 = time.perf_counter()
        self._before_traffic_step()
        respect = {k: v for f in self.features for k, v in f.advance(self, self.vehicle_cfg.dt).items()}
        self.traffic.step(self.vehicle_cfg.dt, self._ego_lane, self._ego_s, self.vehicle.state[:, SPEED], **respect)
        self._next_npc_view = self._traffic_view()
        self.timing["metrics_s"] += t1 - t0
        self.timing["traffic_s"] += time.perf_counter() - t1
        return out

    def _before_traffic_step(self) -> None:
        """Hook for tasks (Follow sets the lead car's commanded speed here)."""

    def _traffic_view(self) -> dict:
        """Snapshot of the traffic's current state: NPC poses, lanes, speeds, activity (and, on the
        CPU sim, the poses as plain floats for SAPIEN)."""
        xy, yaw = self.traffic.poses()
        tr = self.traffic
        view = {"xy": xy, "yaw": yaw, "lane": tr.lane.clone(), "v": tr.v.clone(), "active": tr.active.clone()}
        if self.npcs and not self.gpu_sim_enabled:
            half = 0.5 * yaw[0]
            pq = torch.cat([xy[0], half.cos()[:, None], half.sin()[:, None]], 1)
            view["cpu_poses"] = pq.tolist()
            view["cpu_active"] = view["active"][0].tolist()
        return view

    def _apply_npc_poses(self) -> None:
        # snapshot of the traffic as shown this step: metrics and the expert read this, not the
        # traffic's state, which runs one step ahead. A step prepares it while its frame renders
        # (_step_action); after a reset it is taken now.
        view, self._next_npc_view = self._next_npc_view, None
        self.npc_view = view if view is not None else self._traffic_view()
        if not self.npcs:
            return
        if not self.gpu_sim_enabled:
            # CPU sim holds one env: set the SAPIEN entities directly (ManiSkill's batched setter is
            # far slower per actor), and only the cars that are on the road or just left it.
            for k, (actor, active, (x, y, c, s)) in enumerate(zip(self.npcs, self.npc_view["cpu_active"],
                                                                  self.npc_view["cpu_poses"])):
                if active:
                    ms.set_cpu_pose(actor, sapien.Pose([x, y, 0.0], [c, 0.0, 0.0, s]))
                elif self._npc_shown[k]:
                    ms.set_cpu_pose(actor, sapien.Pose([0.0, 0.0, HIDDEN_Z]))
                self._npc_shown[k] = active
            return
        xy, yaw = self.npc_view["xy"], self.npc_view["yaw"]
        for k, actor in enumerate(self.npcs):
            p = torch.zeros(self.num_envs, 3, device=self.device)
            p[:, :2] = xy[:, k]
            p[:, 2] = torch.where(self.npc_view["active"][:, k], torch.zeros_like(p[:, 2]),
                                  torch.full_like(p[:, 2], HIDDEN_Z))
            actor.set_pose(Pose.create_from_pq(p=p, q=yaw_to_quat(yaw[:, k])))

    def ego_box(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Ego footprint: centre (B, 2), yaw (B,), half extents (2,)."""
        v, s = self.vehicle_cfg, self.vehicle.state
        yaw = s[:, 2]
        off = v.length / 2 - v.rear_overhang
        centre = s[:, :2] + off * torch.stack([torch.cos(yaw), torch.sin(yaw)], -1)
        return centre, yaw, self._ego_half

    def _locate_ego(self) -> None:
        centre, yaw, _ = self.ego_box()
        q = self.locator.locate(centre, yaw)
        self._ego_loc = q
        self._ego_lane, self._ego_s = q["lane"], q["s"]

    def _update_metrics(self, first: torch.Tensor | None = None) -> None:
        m = self.m
        centre, yaw, half = self.ego_box()
        q = self._ego_loc
        # progress is searched just around the car's last route position (see RouteTensors.project)
        progress, lateral = self.route.advance(centre, ROUTE_WINDOW_BACK, ROUTE_WINDOW_AHEAD)
        m["progress_m"] = torch.maximum(m["progress_m"], progress) if first is None else progress.clone()
        m["lateral_error"] = lateral
        m["off_route"] = lateral.abs() > OFF_ROUTE_DISTANCE
        m["heading_error"] = q["heading_error"]
        m["speed_limit"] = self.lane_tensors.speed_limit[q["lane"]]
        # collisions: one overlap test of the ego footprint against NPC cars and static obstacles together
        view = self.npc_view
        nxy, nyaw = view["xy"], view["yaw"]
        M = nxy.shape[1]
        B = self.num_envs
        boxes_c = torch.cat([nxy, self._obst_c[None].expand(B, -1, -1)], 1)
        boxes_yaw = torch.cat([nyaw, self._obst_yaw[None].expand(B, -1)], 1)
        boxes_h = torch.cat([self._car_half[None].expand(B, M, 2), self._obst_h[None].expand(B, -1, -1)], 1)
        hit = obb_overlap(centre[:, None], yaw[:, None], half, boxes_c, boxes_yaw, boxes_h)
        m["collision_vehicle"] = (hit[:, :M] & view["active"]).any(1)
        m["collision_static"] = hit[:, M:].any(1)
        m["off_road"] = q["distance"] > self._offroad_limit
        # lane invasion: part of the car over a lane marking (road lanes only; junctions have none)
        lane_w = self.town.spec.lane_width
        over = (q["lateral"].abs() > lane_w / 2 - half[1] + 0.2) & ~self.lane_tensors.is_junction[q["lane"]]
        m["lane_invasion"] = over & ~m["_over_line"]
        m["_over_line"] = over
        for feature in self.features:
            feature.metrics(self, first)
        self._task_metrics(first)
        if first is not None:  # the start pose counts no infractions
            for k in ("collision_vehicle", "collision_static", "off_road", "off_route", "lane_invasion"):
                m[k][first] = False
            return
        m["num_collisions_vehicle"] += m["collision_vehicle"].to(torch.int32)
        m["num_collisions_static"] += m["collision_static"].to(torch.int32)
        m["num_lane_invasions"] += m["lane_invasion"].to(torch.int32)
        for feature in self.features:
            feature.count(self)

    # ------------------------------------------------------------------ info / metrics
    def route_completion(self) -> torch.Tensor:
        return (self.m["progress_m"] / self.route.length).clamp(0.0, 1.0)

    def driving_score(self) -> torch.Tensor:
        penalty = PENALTY_VEHICLE ** self.m["num_collisions_vehicle"].float() * \
            PENALTY_STATIC ** self.m["num_collisions_static"].float()
        for feature in self.features:
            penalty = penalty * feature.penalty(self)
        return self.route_completion() * penalty

    def evaluate(self) -> dict:
        info = super().evaluate()
        m = self.m
        info.update({k: v.clone() for k, v in m.items() if not k.startswith("_")})
        info["route_completion"] = self.route_completion()
        info["driving_score"] = self.driving_score()
        info["start"] = self._start_idx + 1
        collided = m["collision_vehicle"] | m["collision_static"]
        info["success"] = (self.route.length - m["progress_m"] < 2.0) & ~collided & ~m["off_road"]
        info["fail"] = collided | m["off_road"] | m["off_route"]
        for feature in self.features:  # a feature's own infraction (a walker hit) also ends the episode
            extra = feature.info(self)
            fail = info["fail"] | extra.get("fail", False)
            info.update(extra, fail=fail, success=info["success"] & ~fail)
        info.update(self._task_info())
        return info

    def _task_metrics(self, first: torch.Tensor | None) -> None:
        """Hook: task-specific per-step metrics of the frame just rendered (``first``: envs being reset)."""

    def _task_info(self) -> dict:
        return {}

    def compute_dense_reward(self, obs: Any, action: torch.Tensor, info: dict) -> torch.Tensor:
        terms = self.reward_terms(info)
        total = torch.zeros(self.num_envs, device=self.device)
        for name, value in terms.items():
            info[f"reward_{name}"] = value
            total = total + value
        self._prev_progress = self.m["progress_m"].clone()
        return total

    def progress_rate(self, reference_speed: torch.Tensor) -> torch.Tensor:
        """Metres gained along the route this step / (reference speed · dt), clipped to [-1, 1]:
        driving faster than the reference earns nothing more (docs/architecture.md, rewards)."""
        gained = self.m["progress_m"] - self._prev_progress
        return (gained / (reference_speed * self.vehicle_cfg.dt)).clamp(-1.0, 1.0)

    def driving_terms(self) -> dict[str, torch.Tensor]:
        """The weighted terms every town task shares: lane keeping, smoothness and infractions."""
        w, m = self.reward_weights, self.m
        lane_half = self.town.spec.lane_width / 2
        steer_change = (self.vehicle.state[:, STEER] - self._prev_steer).abs() / self.vehicle_cfg.max_steer
        return {
            "lateral": -w["lateral"] * (m["lateral_error"].abs() / lane_half).clamp(max=2.0),
            "heading": -w["heading"] * (m["heading_error"].abs() / (torch.pi / 4)).clamp(max=2.0),
            "smooth": -w["smooth"] * steer_change,
            "lane_invasion": -w["lane_invasion"] * m["lane_invasion"].float(),
            "collision": -w["collision"] * (m["collision_vehicle"] | m["collision_static"]).float(),
            "off_road": -w["off_road"] * (m["off_road"] | m["off_route"]).float(),
        }

    def reward_terms(self, info: dict) -> dict[str, torch.Tensor]:
        """Named, weighted reward terms (B,) — summed into the reward and reported in info.
        The town base has none (reward 0); tasks define theirs."""
        return {}

    # ------------------------------------------------------------------ expert / observations
    def privileged_state(self) -> dict:
        """Ground truth for the scripted expert: ego pose, route, and the nearest vehicle ahead."""
        s = self.vehicle.state
        near = self.route.s
        progress = self.route.project(s[:, None, :2], near - ROUTE_WINDOW_BACK, near + 5.0)[0][:, 0]
        gap, v_lead = self.vehicle_ahead_on_route()
        for feature in self.features:
            gap, v_lead = feature.expert_gap(self, gap, v_lead)
        return {"rear_xy": s[:, :2], "yaw": s[:, 2], "speed": s[:, SPEED], "routes": self.route,
                "progress": progress, "speed_limit": self.target_speeds(), "lead_gap": gap, "lead_speed": v_lead}

    def target_speeds(self) -> torch.Tensor:
        """Speed the task asks for (B,): the lane's limit unless a task sets a target."""
        return self.m["speed_limit"]

    def vehicle_ahead_on_route(self, corridor: float = 2.6) -> tuple[torch.Tensor, torch.Tensor]:
        """Gap (m) and speed of what is ahead on the route (`drivesim.envs.ahead`)."""
        return vehicle_ahead_on_route(self, corridor)

    @property
    def _default_human_render_camera_configs(self) -> CameraConfig:
        # The chase camera renders with the forward camera's pack too: same look, same sky.
        c = super()._default_human_render_camera_configs
        return CameraConfig(c.uid, c.pose, c.width, c.height, fov=c.fov, near=c.near, far=c.far, mount=c.mount,
                            shader_config=rgbd_shader_config())
