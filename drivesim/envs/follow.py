"""DriveSim-Follow-v0: follow a lead vehicle with a changing speed profile at a safe time gap."""
from __future__ import annotations

from typing import Any

import numpy as np
import torch
from mani_skill.utils.registration import register_env

from drivesim.envs.town_env import DriveSimTownEnv
from drivesim.world.vehicle import SPEED
from scenes.configtools import config_error

SAFE_TIME_GAP = (1.0, 3.0)  # s, while the ego moves at >= 2 m/s
SAFE_STOP_GAP = (2.0, 15.0)  # m, while the ego is (nearly) stopped
LOST_GAP = 60.0  # m: the lead is lost
#: the per-episode shares of steps in ``info`` (they add to 1), which evaluation and the training log report
EPISODE_SHARES = ("safe_band_fraction", "too_close_fraction", "too_far_fraction")


def route_position(route, graph, start_s: float, distance: float) -> tuple[int, float]:
    """(lane, s on that lane) ``distance`` metres along a route that begins ``start_s`` into its first lane."""
    remaining = start_s + distance
    for lane in route.lanes:
        length = graph.lanes[lane].length
        if remaining <= length:
            return lane, remaining
        remaining -= length
    last = route.lanes[-1]
    return last, graph.lanes[last].length


@register_env("DriveSim-Follow-v0", max_episode_steps=1200)
class FollowEnv(DriveSimTownEnv):
    """Follow a lead vehicle at a safe time gap (paper section 4.6.2).

    **Description**: a lead car starts ``lead_distance`` metres ahead of the ego on the ego's
    route and drives it with a changing speed profile — it accelerates, cruises, brakes and
    stops, then goes again. The ego must follow it along the route at a time gap inside the
    safe band (1-3 s while moving; 2-15 m when stopped) without colliding.

    **Randomizations**: the start (``start="random"``), the lead's speed profile (phase speeds
    and durations), optional IDM traffic (``traffic_density``, default 0), LiDAR noise.

    **Success / termination**: success when the ego completes its route; terminated on a
    collision, off-road, off-route (> 8 m from it), or when the lead is lost (gap > 60 m); truncated at
    ``max_episode_steps`` (default 1200 = 60 s).

    **Reward terms** (``info["reward_<term>"]``, weights overridable with ``rewards={...}``):

      - ``gap``: exp(−((time gap − 1.8 s) / 0.8)²) while moving (distance gap to 5 m when stopped);
      - ``too_close``: −1 when the time gap is under the band (or the stopped gap under 2 m);
      - ``progress``: metres gained along the route / (lead speed limit · dt), clipped to [-1, 1] (no gain from speeding);
      - ``lateral``, ``heading``, ``smooth``, ``lane_invasion``, ``collision``, ``off_road``: as in LaneKeep;
      - ``lost``: −1 when the lead is lost.

    Extra info: ``time_gap`` (s), ``distance_gap`` (m, bumper to bumper), ``lead_speed``,
    ``in_safe_band`` / ``gap_too_close`` (bool), ``safe_band_fraction`` (share of this episode's steps in the band),
    ``too_close_fraction`` / ``too_far_fraction`` (the shares under and over it: the three add to 1).
    """

    DEFAULT_REWARDS = {"gap": 1.0, "too_close": 1.0, "progress": 0.3, "lateral": 0.3, "heading": 0.2,
                       "smooth": 0.1, "lane_invasion": 2.0, "collision": 50.0, "off_road": 50.0, "lost": 20.0}
    DEFAULT_TRAFFIC_DENSITY = 0.0
    PHASES = 10

    def __init__(self, *args: Any, lead_distance: float = 18.0, **kwargs: Any):
        if isinstance(lead_distance, bool) or not isinstance(lead_distance, (int, float)) or not 8 <= lead_distance <= 50:
            raise config_error("lead_distance", f"must be a number in [8, 50] m, got {lead_distance!r}")
        self.lead_distance = float(lead_distance)
        traffic = dict(kwargs.pop("traffic", None) or {})
        traffic.setdefault("max_vehicles", 8)
        if traffic["max_vehicles"] < 1:
            raise config_error("traffic.max_vehicles", "Follow needs at least 1 vehicle slot (the lead car)")
        super().__init__(*args, traffic=traffic, **kwargs)

    @property
    def lead_slot(self) -> int:
        return self.traffic_cfg.max_vehicles - 1

    def _reserved_npcs(self) -> int:
        return 1

    def _load_scene(self, options: dict) -> None:
        super()._load_scene(options)
        z = lambda: torch.zeros(self.num_envs, self.PHASES, device=self.device)  # noqa: E731
        self._profile_speed, self._profile_end = z(), z()
        self._band_steps = torch.zeros(self.num_envs, device=self.device)
        self._close_steps = torch.zeros(self.num_envs, device=self.device)
        self._stepped = torch.zeros(self.num_envs, device=self.device)

    def _reset_task(self, env_idx: torch.Tensor, starts: list, rng: np.random.Generator) -> None:
        graph = self.town.lanes
        lanes, s, seqs, speed, ends = [], [], [], [], []
        for start in starts:
            lane, s_lane = route_position(start.route, graph, start.s, self.lead_distance)
            lanes.append(lane)
            s.append(s_lane)
            seqs.append(start.route.lanes)
            # cruise, brake, stop, go ...: (speed m/s, duration s) phases
            sp, du = [], []
            for k in range(self.PHASES):
                kind = k % 4
                if kind == 0:
                    sp.append(rng.uniform(6.0, 9.0)); du.append(rng.uniform(6.0, 10.0))
                elif kind == 1:
                    sp.append(rng.uniform(2.0, 4.0)); du.append(rng.uniform(3.0, 6.0))
                elif kind == 2:
                    sp.append(0.0); du.append(rng.uniform(2.0, 4.0))
                else:
                    sp.append(rng.uniform(7.0, 10.0)); du.append(rng.uniform(5.0, 9.0))
            speed.append(sp)
            ends.append(np.cumsum(du))
        dev = self.device
        self.traffic.place_routed(env_idx, self.lead_slot, seqs, torch.tensor(lanes, device=dev),
                                  torch.tensor(s, device=dev), torch.zeros(len(starts), device=dev))
        self._profile_speed[env_idx] = torch.tensor(np.array(speed), dtype=torch.float32, device=dev)
        self._profile_end[env_idx] = torch.tensor(np.array(ends), dtype=torch.float32, device=dev)

    def _before_traffic_step(self) -> None:
        t = self.elapsed_steps.float().to(self.device) * self.vehicle_cfg.dt
        phase = (t[:, None] >= self._profile_end).sum(1).clamp(max=self.PHASES - 1)
        cmd = torch.gather(self._profile_speed, 1, phase[:, None])[:, 0]
        self.traffic.speed_cmd[:, self.lead_slot] = cmd

    def _lead_gap(self) -> tuple[torch.Tensor, torch.Tensor]:
        ego_s = self.route.s
        view = self.npc_view
        lead_s = self.route.project(view["xy"][:, self.lead_slot, None], ego_s - 10.0, ego_s + 150.0)[0][:, 0]
        gap = lead_s - ego_s - self.vehicle_cfg.length / 2 - 2.25
        return gap, view["v"][:, self.lead_slot]

    def _task_metrics(self, first: torch.Tensor | None) -> None:
        gap, v_lead = self._lead_gap()
        v = self.vehicle.state[:, SPEED]
        time_gap = gap / v.clamp_min(0.1)
        moving = v >= 2.0
        too_close = torch.where(moving, time_gap < SAFE_TIME_GAP[0], gap < SAFE_STOP_GAP[0])
        too_far = torch.where(moving, time_gap > SAFE_TIME_GAP[1], gap > SAFE_STOP_GAP[1])
        in_band = ~(too_close | too_far)
        if first is None:  # count stepped frames only, not the start pose
            self._band_steps = self._band_steps + in_band.float()
            self._close_steps = self._close_steps + too_close.float()
            self._stepped = self._stepped + 1
        else:
            self._band_steps[first] = 0.0
            self._close_steps[first] = 0.0
            self._stepped[first] = 0.0
        stepped = self._stepped.clamp_min(1.0)
        band, close = self._band_steps / stepped, self._close_steps / stepped
        self._follow = {"distance_gap": gap, "time_gap": time_gap, "lead_speed": v_lead, "in_safe_band": in_band,
                        "gap_too_close": too_close, "safe_band_fraction": band, "too_close_fraction": close,
                        "too_far_fraction": ((self._stepped > 0).float() - band - close).clamp_min(0.0),
                        "lead_lost": gap > LOST_GAP}

    def _task_info(self) -> dict:
        return {k: v.clone() for k, v in self._follow.items()}

    def evaluate(self) -> dict:
        info = super().evaluate()
        info["fail"] = info["fail"] | info["lead_lost"]
        return info

    def reward_terms(self, info: dict) -> dict[str, torch.Tensor]:
        w = self.reward_weights
        v = self.vehicle.state[:, SPEED]
        gap, tg = info["distance_gap"], info["time_gap"]
        moving = v >= 2.0
        closeness = torch.where(moving, torch.exp(-((tg - 1.8) / 0.8) ** 2), torch.exp(-((gap - 5.0) / 3.0) ** 2))
        return {
            "gap": w["gap"] * closeness,
            "too_close": -w["too_close"] * info["gap_too_close"].float(),
            "progress": w["progress"] * self.progress_rate(self.m["speed_limit"].clamp_min(1.0)),
            **self.driving_terms(),
            "lost": -w["lost"] * info["lead_lost"].float(),
        }
