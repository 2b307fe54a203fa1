"""Switchable parts of a town's world (``world.traffic_lights``, ``world.pedestrians``, the sun's
``world.weather.shadows``, the NPCs' headlight beams) and the hooks by which `DriveSimTownEnv`
runs them: each builds its scenery, adds its metrics, resets with the episode, shows its state
before a frame renders, advances after it (handing the NPC traffic what it must respect), counts
its infractions and tells the expert where to stop."""
from __future__ import annotations

from typing import Any

import numpy as np
import torch

from drivesim.roads.geometry import obb_overlap
from drivesim.world.headlights import NpcBeams, is_night
from drivesim.world.pedestrians import HALF as PEDESTRIAN_HALF
from drivesim.world.pedestrians import PENALTY_PEDESTRIAN, Pedestrians
from drivesim.world.traffic_lights import PENALTY_RED_LIGHT, TrafficLights
from drivesim.world.vehicle import SPEED
from drivesim.world.weather import follow_sun, sun_entities

FAR = 1e4  # where inactive NPCs are put for the walkers' gap acceptance


class WorldFeature:
    """The hooks around a model of the feature (``model.build(scene)`` adds its scenery); the
    others are no-ops here. ``env`` is the `DriveSimTownEnv`."""

    def __init__(self, model: Any):
        self.model = model

    def build(self, scene: Any) -> None:
        self.model.build(scene)

    def bind(self, env: Any) -> dict[str, torch.Tensor]: return {}  # noqa: E704  (metric keys added to env.m)
    def reset(self, env: Any, env_idx: torch.Tensor, rng: np.random.Generator) -> None: ...
    def show(self, env: Any) -> None: ...
    def advance(self, env: Any, dt: float) -> dict[str, torch.Tensor]: return {}  # noqa: E704  (Traffic.step kwargs)
    def metrics(self, env: Any, first: torch.Tensor | None) -> None: ...
    def count(self, env: Any) -> None: ...
    def penalty(self, env: Any) -> torch.Tensor | float: return 1.0  # noqa: E704
    def info(self, env: Any) -> dict[str, torch.Tensor]: return {}  # noqa: E704  (``fail``: or-ed into the env's)

    def expert_gap(self, env: Any, gap: torch.Tensor, v_lead: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return gap, v_lead


class LightsFeature(WorldFeature):
    def __init__(self, lights: TrafficLights):
        super().__init__(lights)
        self.lights = lights

    def bind(self, env: Any) -> dict[str, torch.Tensor]:
        self.lights.bind(env.lane_tensors, env.num_envs, env.device)
        z = torch.zeros(env.num_envs, device=env.device)
        return {"num_red_lights": z.int(), "red_light": z.bool()}

    def reset(self, env: Any, env_idx: torch.Tensor, rng: np.random.Generator) -> None:
        self.lights.reset(env_idx, rng)

    def show(self, env: Any) -> None:
        self.lights.paint()

    def advance(self, env: Any, dt: float) -> dict[str, torch.Tensor]:
        self.lights.step(dt)
        return {"signals": self.lights.colours()}

    def metrics(self, env: Any, first: torch.Tensor | None) -> None:
        env.m["red_light"] = self.lights.ran_red(env._ego_lane, first)

    def count(self, env: Any) -> None:
        env.m["num_red_lights"] += env.m["red_light"].to(torch.int32)

    def penalty(self, env: Any) -> torch.Tensor:
        return PENALTY_RED_LIGHT ** env.m["num_red_lights"].float()

    def info(self, env: Any) -> dict[str, torch.Tensor]:
        colour, line = self.lights.ego_lights(env._ego_lane, env._ego_s, env.vehicle_cfg.length / 2)
        return {"traffic_light": colour, "stop_line_distance": line}

    def expert_gap(self, env: Any, gap: torch.Tensor, v_lead: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.lights.stop_ahead(env._ego_lane, env._ego_s, env.vehicle.state[:, SPEED],
                                      env.vehicle_cfg.length / 2, gap, v_lead)


class PedestriansFeature(WorldFeature):
    def __init__(self, pedestrians: Pedestrians):
        super().__init__(pedestrians)
        self.peds = pedestrians

    def bind(self, env: Any) -> dict[str, torch.Tensor]:
        self.peds.bind(env.num_envs, env.device)
        self._half = torch.tensor(PEDESTRIAN_HALF, dtype=torch.float32, device=env.device)
        z = torch.zeros(env.num_envs, device=env.device)
        return {"num_collisions_pedestrian": z.int(), "collision_pedestrian": z.bool()}

    def reset(self, env: Any, env_idx: torch.Tensor, rng: np.random.Generator) -> None:
        self.peds.reset(env_idx, rng)

    def show(self, env: Any) -> None:
        xy, yaw, on_road = self.peds.poses()
        self.peds.apply_poses(not env.gpu_sim_enabled, xy, yaw)
        t = lambda a: torch.as_tensor(a, dtype=torch.float32, device=env.device)  # noqa: E731
        self.shown = {"xy": t(xy), "yaw": t(yaw), "on_road": torch.as_tensor(on_road, device=env.device)}

    def advance(self, env: Any, dt: float) -> dict[str, torch.Tensor]:
        view, s = env.npc_view, env.vehicle.state
        active = view["active"].cpu().numpy()
        xy = np.where(active[..., None], view["xy"].cpu().numpy(), FAR)
        cars_xy = np.concatenate([xy, s[:, None, :2].cpu().numpy()], 1)
        cars_v = np.concatenate([view["v"].cpu().numpy(), s[:, None, SPEED].cpu().numpy()], 1)
        cars_yaw = np.concatenate([view["yaw"].cpu().numpy(), s[:, None, 2].cpu().numpy()], 1)
        self.peds.step(dt, cars_xy, cars_v, cars_yaw)
        return {"obstacles": self.peds.obstacles()}

    def metrics(self, env: Any, first: torch.Tensor | None) -> None:
        centre, yaw, half = env.ego_box()
        hit = obb_overlap(centre[:, None], yaw[:, None], half, self.shown["xy"], self.shown["yaw"], self._half)
        env.m["collision_pedestrian"] = hit.any(1)
        if first is not None:
            env.m["collision_pedestrian"][first] = False

    def count(self, env: Any) -> None:
        env.m["num_collisions_pedestrian"] += env.m["collision_pedestrian"].to(torch.int32)

    def penalty(self, env: Any) -> torch.Tensor:
        return PENALTY_PEDESTRIAN ** env.m["num_collisions_pedestrian"].float()

    def info(self, env: Any) -> dict[str, torch.Tensor]:
        return {"fail": env.m["collision_pedestrian"]}

    def expert_gap(self, env: Any, gap: torch.Tensor, v_lead: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """A walker on the road ahead within the road's width of the route: stop 2 m short of it."""
        if self.shown["xy"].shape[1] == 0:
            return gap, v_lead
        ego_s = env.route.s
        ps, plat = env.route.project(self.shown["xy"], ego_s, ego_s + 40.0)
        ahead = self.shown["on_road"] & (plat.abs() < env.town.spec.road_half_width + 0.5) & (ps > ego_s[:, None]) \
            & (ps < env.route.length[:, None] - 1e-3)
        d = torch.where(ahead, ps - ego_s[:, None] - env.vehicle_cfg.length / 2 - 2.0, torch.full_like(ps, 1e3))
        d = d.min(1).values
        use = d < gap
        return torch.where(use, d, gap), torch.where(use, torch.zeros_like(v_lead), v_lead)


class ShadowsFeature(WorldFeature):
    """``world.weather.shadows``: the sun's shadow box is centred on the ego before each frame
    (the sun itself is the env's ``_load_lighting``)."""

    def __init__(self) -> None:
        super().__init__(None)
        self.suns: list[list] | None = None

    def build(self, scene: Any) -> None: ...

    def show(self, env: Any) -> None:
        if self.suns is None:  # the sun is added after the scene is built (_load_lighting)
            self.suns = sun_entities(env.scene)
        follow_sun(self.suns, env.vehicle.state[:, :2])


class NpcBeamsFeature(WorldFeature):
    """With ``world.weather``: at night the NPC cars nearest the ego light the road
    (`drivesim.world.headlights.NpcBeams`), placed on the traffic as this frame shows it."""

    def __init__(self, count: int) -> None:
        super().__init__(NpcBeams(count))

    def show(self, env: Any) -> None:
        view = env.npc_view
        self.model.show(is_night(env.weather_state), env.vehicle.state[:, :2], view["xy"], view["yaw"], view["active"])


def world_features(world_cfg: Any, town: Any) -> list[WorldFeature]:
    """The features ``world_cfg`` turns on, in the order their hooks run."""
    features: list[WorldFeature] = []
    if world_cfg.traffic_lights.enabled:
        features.append(LightsFeature(TrafficLights(town, world_cfg.traffic_lights)))
    if world_cfg.pedestrians.enabled:
        features.append(PedestriansFeature(Pedestrians(town, world_cfg.pedestrians)))
    if world_cfg.weather.shadows:
        features.append(ShadowsFeature())
    if world_cfg.weather.enabled and world_cfg.weather.npc_beams:
        features.append(NpcBeamsFeature(world_cfg.weather.npc_beams))
    return features
