"""DriveSim-Navigate-v0: drive a random route across the town through signalised junctions."""
from __future__ import annotations

from typing import Any

import numpy as np
import torch
from mani_skill.utils.registration import register_env

from drivesim.envs.lane_keep import LaneKeepEnv
from scenes.configtools import config_error
from scenes.town import random_route, seeded_route


@register_env("DriveSim-Navigate-v0", max_episode_steps=6000)
class NavigateEnv(LaneKeepEnv):
    """Drive from one point of the town to another, scored like the CARLA leaderboard.

    **Description**: the ego starts at a random spot on a road lane and is given the shortest
    route to a random road lane ``route_length`` metres away (default 300–900 m, through any
    number of junctions), among IDM traffic that changes lanes on multi-lane roads
    (``traffic.lane_changes``, MOBIL), with traffic lights on at the four-way junctions
    (``world.traffic_lights``), walkers who cross at the zebras (``world.pedestrians``) and the
    weather on (``world.weather``; drawn per episode unless any of its keys is given); pass
    ``{"enabled": False}`` to drive without any of them.
    ``start=1..4`` drives the town's fixed Start k route instead; ``reset(options={"route_seed":
    N})`` drives the route that N names (`scenes.town.seeded_route`: the same for every traffic
    seed, as a benchmark suite's routes are).

    **Randomizations**: the route (start spot and goal), NPC traffic, the lights' offsets, the
    walkers' places, speeds and trips, the time of day (7–17 h), fog and rain; all drawn from
    ``reset(seed)``.

    **Success / termination**: success at the route's end (within 2 m); terminated on a
    collision (vehicle, static or pedestrian), driving off the road, leaving the route by more than 8 m (CARLA's route
    deviation), or when the agent is blocked: no progress along the route for ``blocked_s``
    seconds (CARLA's 180 s); truncated at ``max_episode_steps`` (6000 = 300 s, the timeout).
    ``info`` holds the leaderboard's infractions (``num_collisions_pedestrian``,
    ``num_collisions_vehicle``, ``num_collisions_static``, ``num_red_lights``, ``off_road``,
    ``off_route``, ``blocked``) and ``driving_score`` = route completion × 0.50 per pedestrian
    hit × 0.60 per vehicle collision × 0.65 per static one × 0.70 per red light.

    **Reward terms**: LaneKeep's (progress, speed, lateral, heading, smooth, lane invasion,
    collision, off-road, success) plus ``red_light``: −1 on entering a junction on red, and
    ``score`` (off by default): the change in the driving score each step, so that
    ``rewards={"score": 100, ...}`` makes the return 100 × the episode's driving score.
    """

    #: ``score``: the step's change in the driving score, times the weight (0: off). Its sum over an
    #: episode is the weight times the episode's final driving score, so a return aligned with the
    #: leaderboard's score: each infraction costs its penalty's share of the route driven so far.
    DEFAULT_REWARDS = {**LaneKeepEnv.DEFAULT_REWARDS, "red_light": 20.0, "score": 0.0}
    DEFAULT_TRAFFIC_DENSITY = 3.0

    def __init__(self, *args: Any, start: Any = "random", route_length: tuple[float, float] = (300.0, 900.0),
                 blocked_s: float = 180.0, world: dict | None = None, traffic: dict | None = None, **kwargs: Any):
        if not (isinstance(route_length, (list, tuple)) and len(route_length) == 2
                and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in route_length)
                and 50.0 <= route_length[0] <= route_length[1] <= 5000.0):
            raise config_error("route_length", f"must be [min, max] metres with 50 <= min <= max <= 5000, "
                                               f"got {route_length!r}")
        if isinstance(blocked_s, bool) or not isinstance(blocked_s, (int, float)) or not 1.0 <= blocked_s <= 3600.0:
            raise config_error("blocked_s", f"must be a number of seconds in [1, 3600], got {blocked_s!r}")
        self.route_length = (float(route_length[0]), float(route_length[1]))
        self.blocked_s = float(blocked_s)
        given_weather = set((world or {}).get("weather") or {}) - {"enabled"}
        world = _switched_on(world, "world", ("traffic_lights", "pedestrians", "weather"))
        if not given_weather and world["weather"].get("enabled"):  # a new time of day, fog and rain each episode
            # unless the weather is given (or turned off)
            world["weather"] = {"randomize": True, **world["weather"]}
        traffic = _switched_on(traffic, "traffic", ("lane_changes",))
        self._nav_starts: dict[int, Any] = {}
        self._route_seed: int | None = None
        super().__init__(*args, start=start, world=world, traffic=traffic, **kwargs)

    def _load_scene(self, options: dict) -> None:
        super()._load_scene(options)
        z = lambda dtype=torch.float32: torch.zeros(self.num_envs, dtype=dtype, device=self.device)  # noqa: E731
        self.m.update(blocked=z(torch.bool), _stalled_steps=z(torch.int32), _stall_progress=z(), _scored=z())

    def _initialize_episode(self, env_idx: torch.Tensor, options: dict) -> None:
        route_seed = (options or {}).get("route_seed")
        if route_seed is not None and (isinstance(route_seed, bool) or not isinstance(route_seed, (int, np.integer))
                                       or route_seed < 0):
            raise config_error("options.route_seed", f"must be a non-negative integer, got {route_seed!r}")
        self._route_seed = None if route_seed is None else int(route_seed)
        super()._initialize_episode(env_idx, options)

    def _sample_start_poses(self, env_idx: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        if self.start_choice != "random":
            return super()._sample_start_poses(env_idx)
        self._start_idx[env_idx] = 0
        for e in env_idx.tolist():
            draw = int(self._batched_episode_rng[e].randint(2**31))  # drawn either way: the traffic's stream
            if self._route_seed is not None:
                self._nav_starts[e] = seeded_route(self.town.lanes, self._route_seed, *self.route_length)
            else:
                self._nav_starts[e] = random_route(self.town.lanes, np.random.default_rng(draw), *self.route_length)
            self.route.reserve(len(self._nav_starts[e].route.points) + 1)
        starts = [self._nav_starts[e] for e in env_idx.tolist()]
        xy = torch.tensor(np.stack([s.position for s in starts]), dtype=torch.float32, device=self.device)
        yaw = torch.tensor([s.yaw for s in starts], dtype=torch.float32, device=self.device)
        return xy, yaw

    def _episode_starts(self, env_idx: torch.Tensor) -> list:
        if self.start_choice != "random":
            return super()._episode_starts(env_idx)
        return [self._nav_starts[e] for e in env_idx.tolist()]

    def _task_metrics(self, first: torch.Tensor | None) -> None:
        m = self.m
        moved = m["progress_m"] > m["_stall_progress"] + 0.5
        m["_stall_progress"] = torch.where(moved, m["progress_m"], m["_stall_progress"])
        m["_stalled_steps"] = torch.where(moved, torch.zeros_like(m["_stalled_steps"]), m["_stalled_steps"] + 1)
        if first is not None:
            m["_stall_progress"][first] = m["progress_m"][first]
            m["_stalled_steps"][first] = 0
        m["blocked"] = m["_stalled_steps"] * self.vehicle_cfg.dt >= self.blocked_s

    def evaluate(self) -> dict:
        info = super().evaluate()
        info["fail"] = info["fail"] | self.m["blocked"]
        return info

    def reward_terms(self, info: dict) -> dict[str, torch.Tensor]:
        terms = super().reward_terms(info)
        red = self.m["red_light"] if self.lights is not None else torch.zeros_like(info["success"])
        terms["red_light"] = -self.reward_weights["red_light"] * red.float()
        if self.reward_weights["score"]:  # the episode's score so far is zeroed with the episode's metrics
            score = info["driving_score"]
            terms["score"] = self.reward_weights["score"] * (score - self.m["_scored"])
            self.m["_scored"] = score.clone()
        return terms


def _switched_on(section: dict | None, name: str, keys: tuple[str, ...]) -> dict:
    """``section`` with each of ``keys`` enabled unless it says ``enabled: false``."""
    section = dict(section or {})
    for key in keys:
        if not isinstance(section.get(key, {}), dict):
            raise config_error(f"{name}.{key}", f"expected a dict, got {section[key]!r}")
        section[key] = {"enabled": True, **section.get(key, {})}
    return section
