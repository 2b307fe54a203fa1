"""NPC traffic: vehicles that follow lanes through junctions with IDM car-following (batched torch).

Each env holds up to ``max_vehicles`` NPCs; a vehicle's state is (lane, s along the lane,
speed) plus the next two lanes it has chosen. Per step, for every NPC:

1. the leader is the nearest vehicle (NPC or ego) ahead on its lane or its next two lanes;
2. junction right-of-way: a vehicle may enter a junction only when no vehicle from another
   approach is inside it, and of several arriving in one step only the lowest-numbered one
   goes (the others stop at the line); the ego counts as an occupant from
   ``ego_commit_distance`` before the junction on (unless it waits at a red light); a red
   light, and an amber one the vehicle can stop for, holds its approach the same way;
3. the Intelligent Driver Model (Treiber et al. 2000) gives the acceleration;
4. speed and arc length are integrated and vehicles move onto their next lane.

"Routed" NPCs (the Follow task's lead car) take their next lanes from a route instead of at
random, and can be given a commanded speed that IDM may only lower.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch

from drivesim.world.lane_change import LaneChangeConfig, idm_accel, mobil_targets
from drivesim.roads.lane_tensors import LaneTensors
from drivesim.world.traffic_lights import AMBER, RED, STOP_LINE_OFFSET
from scenes.configtools import require

INF = 1e9


@dataclass
class TrafficConfig:
    """IDM parameters (SI units) and spawning. ``density`` is NPC vehicles per km of road lane."""

    density: float = 4.0
    max_vehicles: int = 16
    accel: float = 1.5
    decel: float = 3.0
    time_headway: float = 1.2
    min_gap: float = 2.5
    delta: float = 4.0
    speed_factor: tuple[float, float] = (0.7, 1.0)
    car_length: float = 4.5
    spawn_spacing: float = 12.0
    ego_clearance: float = 25.0
    ego_commit_distance: float = 15.0  # m before a junction from which the ego holds it
    lane_changes: LaneChangeConfig = field(default_factory=LaneChangeConfig)  # MOBIL (drivesim.world.lane_change)

    def validate(self, prefix: str) -> None:
        require(self.density >= 0, f"{prefix}.density", f"must be >= 0, got {self.density}")
        require(0 <= self.max_vehicles <= 256, f"{prefix}.max_vehicles", f"must be in [0, 256], got {self.max_vehicles}")
        for key in ("accel", "decel", "time_headway", "min_gap", "delta", "car_length", "spawn_spacing"):
            require(getattr(self, key) > 0, f"{prefix}.{key}", f"must be > 0, got {getattr(self, key)}")
        lo, hi = self.speed_factor
        require(0 < lo <= hi <= 1.5, f"{prefix}.speed_factor", f"must satisfy 0 < min <= max <= 1.5, got {self.speed_factor}")
        self.lane_changes.validate(f"{prefix}.lane_changes")


class Traffic:
    """Batched NPC vehicles for ``num_envs`` envs on one town's lanes."""

    def __init__(self, lanes: LaneTensors, num_envs: int, cfg: TrafficConfig, device: torch.device | str = "cpu"):
        self.lanes, self.cfg, self.device = lanes, cfg, torch.device(device)
        B, M = num_envs, cfg.max_vehicles
        z = lambda dtype=torch.float32: torch.zeros(B, M, dtype=dtype, device=self.device)  # noqa: E731
        self.lane, self.s, self.v, self.v0 = z(torch.long), z(), z(), z()
        self.path = torch.zeros(B, M, 2, dtype=torch.long, device=self.device)  # next two lanes
        self.active = z(torch.bool)
        self.routed = z(torch.bool)
        self.lat, self.lat_rate = z(), z()  # sideways offset from the lane (m) while changing lanes, and its rate
        self.since_change = torch.full((B, M), 1e3, device=self.device)  # s since the last lane change
        self._steps = 0
        self.lane_changes = 0  # made since construction (all envs)
        self.speed_cmd = torch.full((B, M), -1.0, device=self.device)  # < 0: no command
        self.route_next = torch.full((B, len(lanes.length)), -1, dtype=torch.long, device=self.device)
        self.gen = torch.Generator(device=self.device)
        self.gen.manual_seed(0)
        self._road_lanes = np.flatnonzero(~lanes.is_junction.cpu().numpy())
        self._road_len = lanes.length.cpu().numpy()[self._road_lanes]

    @property
    def num_vehicles(self) -> int:
        return self.cfg.max_vehicles

    # ------------------------------------------------------------------ reset
    def reset(self, env_idx: torch.Tensor, rng: np.random.Generator, ego_xy: np.ndarray,
              avoid_lanes: list[list[int]] | None = None, reserve: int = 0, seed: int | None = None) -> None:
        """Respawn the NPCs of envs ``env_idx`` at random on road lanes, clear of the ego.

        ``ego_xy`` (len(env_idx), 2); ``avoid_lanes`` per env: lanes kept free (e.g. the first lanes of
        the ego's route, so nobody spawns right in front of it); ``reserve`` slots at the end stay empty
        for the task (e.g. a lead car placed with `place_routed`)."""
        if seed is not None:
            self.gen.manual_seed(int(seed))
        env_idx = env_idx.to(self.device)
        total_km = float(self._road_len.sum()) / 1000.0
        count = max(0, min(self.cfg.max_vehicles - reserve, int(round(self.cfg.density * total_km))))
        M = self.cfg.max_vehicles
        lane = np.zeros((len(env_idx), M), dtype=np.int64)
        s = np.zeros((len(env_idx), M), dtype=np.float32)
        active = np.zeros((len(env_idx), M), dtype=bool)
        v0 = np.zeros((len(env_idx), M), dtype=np.float32)
        lanes_np = self.lanes.points.cpu().numpy()
        cum_np = self.lanes.cum.cpu().numpy()
        limit_np = self.lanes.speed_limit.cpu().numpy()
        p = self._road_len / self._road_len.sum()
        for row in range(len(env_idx)):
            taken: list[np.ndarray] = [np.asarray(ego_xy[row], dtype=np.float64)]
            clearance = [self.cfg.ego_clearance]
            avoid = set(avoid_lanes[row]) if avoid_lanes else set()
            k = 0
            for _ in range(count * 20):
                if k >= count:
                    break
                li = int(rng.choice(self._road_lanes, p=p))
                si = float(rng.uniform(2.0, max(2.5, self.lanes.length[li].item() - 2.0)))
                if li in avoid:
                    continue
                xy = np.array([np.interp(si, cum_np[li], lanes_np[li, :, 0]), np.interp(si, cum_np[li], lanes_np[li, :, 1])])
                if any(np.linalg.norm(xy - t) < c for t, c in zip(taken, clearance)):
                    continue
                taken.append(xy)
                clearance.append(self.cfg.spawn_spacing)
                lane[row, k], s[row, k], active[row, k] = li, si, True
                v0[row, k] = limit_np[li] * rng.uniform(*self.cfg.speed_factor)
                k += 1
        t = lambda a: torch.as_tensor(a, device=self.device)  # noqa: E731
        self.lane[env_idx], self.s[env_idx], self.active[env_idx] = t(lane), t(s), t(active)
        self.v0[env_idx] = t(v0)
        self.v[env_idx] = 0.5 * self.v0[env_idx]
        self.lat[env_idx] = 0.0
        self.routed[env_idx] = False
        self.speed_cmd[env_idx] = -1.0
        self.route_next[env_idx] = -1
        n1 = self._choose_next(self.lane[env_idx], env_idx)
        self.path[env_idx, :, 0] = n1
        self.path[env_idx, :, 1] = self._choose_next(n1, env_idx)

    def place_routed(self, env_idx: torch.Tensor, slot: int, route_lanes: list[list[int]], lane: torch.Tensor,
                     s: torch.Tensor, speed: torch.Tensor) -> None:
        """Put NPC ``slot`` of each env in ``env_idx`` on the ego's route (Follow's lead car)."""
        env_idx = env_idx.to(self.device)
        for row, e in enumerate(env_idx.tolist()):
            nxt = self.route_next[e]
            nxt[:] = -1
            seq = route_lanes[row]
            nxt[torch.tensor(seq[:-1], dtype=torch.long, device=self.device)] = torch.tensor(seq[1:], device=self.device)
        self.lane[env_idx, slot] = lane.to(self.device)
        self.s[env_idx, slot] = s.to(self.device).float()
        self.v[env_idx, slot] = speed.to(self.device).float()
        self.v0[env_idx, slot] = self.lanes.speed_limit[self.lane[env_idx, slot]]
        self.active[env_idx, slot] = True
        self.routed[env_idx, slot] = True
        n1 = self._choose_next(self.lane[env_idx], env_idx)
        self.path[env_idx, :, 0] = n1
        self.path[env_idx, :, 1] = self._choose_next(n1, env_idx)

    # ------------------------------------------------------------------ step
    def step(self, dt: float, ego_lane: torch.Tensor | None, ego_s: torch.Tensor | None,
             ego_v: torch.Tensor | None, signals: torch.Tensor | None = None,
             obstacles: torch.Tensor | None = None) -> None:
        """Advance all NPCs by ``dt``; the ego (per env: lane, s, speed) is a leader and a junction
        occupant. ``ego_lane=None``: traffic without an ego. ``signals`` (B, lanes): the colour of
        each lane's traffic light (`drivesim.world.traffic_lights`), None without lights. ``obstacles``
        (B, K, 2): (lane, arc length) of standing obstacles such as walkers on the road (lane −1:
        none), each a standing leader."""
        cfg, L = self.cfg, self.lanes
        B, M = self.lane.shape
        if M == 0:
            return
        has_ego = ego_lane is not None
        if not has_ego:
            ego_lane = torch.zeros(B, dtype=torch.long, device=self.device)
            ego_s = ego_v = torch.zeros(B, device=self.device)
        lane, s, v = self.lane, self.s, self.v
        n1, n2 = self.path[..., 0], self.path[..., 1]
        length = L.length[lane]
        rem = length - s
        # all vehicles j: NPCs then the ego
        lane_j = torch.cat([lane, ego_lane[:, None]], 1)  # (B, V)
        s_j = torch.cat([s, ego_s[:, None].float()], 1)
        v_j = torch.cat([v, ego_v[:, None].float()], 1)
        act_j = torch.cat([self.active, torch.full((B, 1), has_ego, dtype=torch.bool, device=self.device)], 1)

        li, lj = lane[:, :, None], lane_j[:, None, :]
        si, sj = s[:, :, None], s_j[:, None, :]
        d = torch.full((B, M, M + 1), INF, device=self.device)
        d = torch.where((lj == li) & (sj > si), sj - si, d)
        d = torch.where(lj == n1[:, :, None], rem[:, :, None] + sj, d)
        d = torch.where(lj == n2[:, :, None], rem[:, :, None] + L.length[n1][:, :, None] + sj, d)
        # a car on a connector that leaves the same lane (turning where i goes straight on) leads i
        # while it is still on the stretch the two paths share
        shared = L.shared_start[li, lj]
        d = torch.where((shared > 0) & (sj > si) & (sj < shared), sj - si, d)
        shared_next = L.shared_start[n1[:, :, None], lj]
        d = torch.where((shared_next > 0) & (sj < shared_next), rem[:, :, None] + sj, d)
        eye = torch.eye(M, M + 1, dtype=torch.bool, device=self.device)[None]
        d = torch.where(eye | ~act_j[:, None, :], torch.full_like(d, INF), d)
        dist, lead = d.min(-1)
        gap = dist - cfg.car_length
        v_lead = torch.gather(v_j, 1, lead)
        if obstacles is not None:
            o_lane, o_s = obstacles[..., 0].long()[:, None], obstacles[..., 1][:, None]  # (B, 1, K)
            d_o = torch.where((o_lane == li) & (o_s > si), o_s - si, torch.full_like(o_s.expand(-1, M, -1), INF))
            d_o = torch.where((o_lane == n1[:, :, None]) & (o_lane >= 0), rem[:, :, None] + o_s, d_o)
            gap_o = d_o.min(-1).values - cfg.car_length / 2 - 1.0
            v_lead = torch.where(gap_o < gap, torch.zeros_like(v_lead), v_lead)
            gap = torch.minimum(gap, gap_o)

        # junction right-of-way: stop at the end of the lane while another approach occupies the junction
        approaching = ~L.is_junction[lane] & L.is_junction[n1]
        node_in = L.node[n1]
        occ_node = torch.where(L.is_junction[lane_j] & act_j, L.node[lane_j], torch.full_like(lane_j, -2))
        occ_pred = L.pred[lane_j]
        # an ego about to enter a junction already holds it (NPCs yield; the ego cannot be relied on to)
        ego_next_node = L.node[L.succ[ego_lane, 0].clamp_min(0)]
        ego_commits = ~L.is_junction[ego_lane] & (L.length[ego_lane] - ego_s < cfg.ego_commit_distance) & has_ego
        if signals is not None:  # an ego waiting at its red line holds nothing
            ego_commits &= torch.gather(signals, 1, ego_lane[:, None])[:, 0] != RED
        occ_node[:, -1] = torch.where(ego_commits, ego_next_node, occ_node[:, -1])
        occ_pred[:, -1] = torch.where(ego_commits, ego_lane, occ_pred[:, -1])
        blocked = ((occ_node[:, None, :] == node_in[:, :, None]) & (occ_pred[:, None, :] != lane[:, :, None])).any(-1)
        blocked &= approaching
        stop_gap = rem - STOP_LINE_OFFSET
        if signals is not None:  # red: stop if braking hard can; amber: only if braking comfortably can
            light = torch.gather(signals, 1, lane)
            can_stop = stop_gap > v * v / (2 * cfg.decel)
            can_stop_hard = stop_gap > v * v / (6 * cfg.decel)
            blocked |= approaching & (((light == RED) & can_stop_hard) | ((light == AMBER) & can_stop))
        use_stop = blocked & (stop_gap < gap)
        gap = torch.where(use_stop, stop_gap, gap)
        v_lead = torch.where(use_stop, torch.zeros_like(v_lead), v_lead)

        # IDM
        v0 = torch.where(self.speed_cmd >= 0, torch.minimum(self.speed_cmd, self.v0), self.v0)
        # the lane's limit, and the next lane's in time to brake for it comfortably (junction turns)
        v_next = L.speed_limit[n1]
        v_allowed = torch.maximum(v_next, torch.sqrt(v_next ** 2 + 2.0 * cfg.decel * rem.clamp_min(0.0)))
        v0 = torch.minimum(v0, torch.minimum(L.speed_limit[lane], v_allowed)).clamp_min(0.0)
        a = idm_accel(cfg, v, v0, gap, v_lead)
        change_to = None
        if cfg.lane_changes.enabled:
            every = max(1, round(cfg.lane_changes.interval_s / dt))
            deciding = (torch.arange(M, device=self.device)[None] + self._steps) % every == 0
            v0_j = torch.cat([self.v0, L.speed_limit[ego_lane][:, None]], 1)
            change_to, s_there = mobil_targets(self, cfg, lane_j, s_j, v_j, act_j, v0_j, a, v0, deciding.expand(B, M))
            self.since_change += dt
        self._steps += 1
        v_new = (v + a * dt).clamp_min(0.0)
        s_new = s + 0.5 * (v + v_new) * dt

        # at most one new entrant per junction per step (lowest index wins); others wait at the line
        entering = approaching & (s_new >= length) & self.active
        same_node = (node_in[:, :, None] == node_in[:, None, :]) & entering[:, None, :] & entering[:, :, None]
        earlier = torch.tril(torch.ones(M, M, dtype=torch.bool, device=self.device), diagonal=-1)[None]
        other_approach = lane[:, :, None] != lane[:, None, :]
        lose = (same_node & earlier & other_approach).any(-1) | (entering & blocked)
        s_new = torch.where(lose, length - 0.05, s_new)
        v_new = torch.where(lose, torch.zeros_like(v_new), v_new)

        # move onto the next lane (one hop suffices: a step covers < 2 m, every lane is longer)
        over = (s_new >= length) & self.active
        s_new = torch.where(over, s_new - length, s_new)
        lane_new = torch.where(over, n1, lane)
        fresh = self._choose_next(n2, torch.arange(B, device=self.device))
        self.path[..., 0] = torch.where(over, n2, n1)
        self.path[..., 1] = torch.where(over, fresh, n2)
        self.lane, self.s, self.v = lane_new, torch.where(self.active, s_new, s), torch.where(self.active, v_new, v)
        if change_to is not None:  # lane changes on: the slide across goes on, new changes start
            self.lat = torch.sign(self.lat) * (self.lat.abs() - self.lat_rate * dt).clamp_min(0.0)
            self._change_lanes(change_to >= 0, change_to, s_there + (s_new - s))

    def _change_lanes(self, mask: torch.Tensor, target: torch.Tensor, s_target: torch.Tensor) -> None:
        """Move the NPCs in ``mask`` to lane ``target`` at ``s_target``; their pose slides across."""
        if not bool(mask.any()):
            return
        self.lane_changes += int(mask.sum())
        old_xy, _ = self.lanes.pose(self.lane, self.s)
        lane = torch.where(mask, target, self.lane)
        s = torch.where(mask, s_target.clamp_max(self.lanes.length[lane] - 0.1), self.s)
        new_xy, yaw = self.lanes.pose(lane, s)
        normal = torch.stack([-torch.sin(yaw), torch.cos(yaw)], -1)
        offset = ((old_xy - new_xy) * normal).sum(-1)
        self.lat = torch.where(mask, offset + self.lat, self.lat)
        self.since_change = torch.where(mask, torch.zeros_like(self.since_change), self.since_change)
        self.lat_rate = torch.where(mask, self.lat.abs() / self.cfg.lane_changes.duration_s, self.lat_rate)
        self.lane, self.s = lane, s
        B = lane.shape[0]
        n1 = self._choose_next(lane, torch.arange(B, device=self.device))
        self.path[..., 0] = torch.where(mask, n1, self.path[..., 0])
        self.path[..., 1] = torch.where(mask, self._choose_next(self.path[..., 0], torch.arange(B, device=self.device)),
                                        self.path[..., 1])

    # ------------------------------------------------------------------ queries
    def poses(self) -> tuple[torch.Tensor, torch.Tensor]:
        """Centre xy (B, M, 2) and yaw (B, M) of every NPC (inactive ones too: park them yourself),
        shifted sideways while it changes lanes."""
        xy, yaw = self.lanes.pose(self.lane, self.s)
        if not self.cfg.lane_changes.enabled:
            return xy, yaw
        return xy + self.lat[..., None] * torch.stack([-torch.sin(yaw), torch.cos(yaw)], -1), yaw

    def _choose_next(self, lane: torch.Tensor, env_idx: torch.Tensor) -> torch.Tensor:
        """A successor of each lane: the route's for routed NPCs, else uniformly at random."""
        n = self.lanes.n_succ[lane].clamp_min(1)
        u = torch.rand(lane.shape, generator=self.gen, device=self.device)
        pick = torch.minimum((u * n).long(), n - 1)
        rnd = torch.gather(self.lanes.succ[lane], -1, pick[..., None]).squeeze(-1)
        routed = self.routed[env_idx]
        along = torch.gather(self.route_next[env_idx], 1, lane)
        return torch.where(routed & (along >= 0), along, rnd)
