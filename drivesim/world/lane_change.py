"""Lane changes for the NPC traffic on multi-lane roads: MOBIL (Kesting, Treiber & Helbing 2007).

Every ``interval_s`` an NPC on a road lane with a same-direction neighbour weighs a change to
each side: it changes when its own IDM acceleration there, plus ``politeness`` times the gain of
the car that would follow it, beats staying by ``threshold`` m/s², and the new follower would
not have to brake harder than ``safe_decel`` (the ego counts as a follower and as a leader).
``keep_right`` biases the choice to the right-hand lane, so a car that has overtaken moves back.
No change within ``junction_clearance`` metres of a junction, and never for routed NPCs
(Follow's lead car). The car's pose slides across in ``duration_s``; its lane is the new one
at once. A car overtakes a slow or stopped one this way.
"""
from __future__ import annotations

from dataclasses import dataclass

import torch

from scenes.configtools import require

INF = 1e9


@dataclass
class LaneChangeConfig:
    enabled: bool = False
    politeness: float = 0.3
    threshold: float = 0.2
    safe_decel: float = 4.0
    interval_s: float = 1.0
    duration_s: float = 2.0
    junction_clearance: float = 20.0
    keep_right: float = 0.1  # m/s² in favour of the right-hand lane (MOBIL's asymmetric rule)
    cooldown_s: float = 4.0  # no second change sooner

    def validate(self, prefix: str) -> None:
        require(0.0 <= self.politeness <= 1.0, f"{prefix}.politeness", f"must be in [0, 1], got {self.politeness}")
        require(self.threshold >= 0.0, f"{prefix}.threshold", f"must be >= 0, got {self.threshold}")
        require(0.0 <= self.keep_right <= self.threshold + 1.0, f"{prefix}.keep_right",
                f"must be in [0, threshold + 1], got {self.keep_right}")
        for key in ("safe_decel", "interval_s", "duration_s", "cooldown_s"):
            require(getattr(self, key) > 0, f"{prefix}.{key}", f"must be > 0, got {getattr(self, key)}")
        require(self.junction_clearance >= 0, f"{prefix}.junction_clearance",
                f"must be >= 0, got {self.junction_clearance}")


def idm_accel(cfg, v: torch.Tensor, v0: torch.Tensor, gap: torch.Tensor, v_lead: torch.Tensor) -> torch.Tensor:
    """The Intelligent Driver Model's acceleration (``cfg``: a `TrafficConfig`)."""
    s_star = cfg.min_gap + torch.clamp(v * cfg.time_headway + v * (v - v_lead) / (2 * (cfg.accel * cfg.decel) ** 0.5),
                                       min=0.0)
    free = 1 - (v / v0.clamp_min(0.1)) ** cfg.delta
    free = torch.where(v0 < 0.1, -torch.ones_like(free), free)
    return (cfg.accel * (free - (s_star / gap.clamp_min(0.1)) ** 2)).clamp(-3 * cfg.decel, cfg.accel)


def _neighbours(target: torch.Tensor, s_t: torch.Tensor, lane_j: torch.Tensor, s_j: torch.Tensor,
                act_j: torch.Tensor, self_mask: torch.Tensor) -> tuple[torch.Tensor, ...]:
    """For each NPC i: the nearest vehicle ahead of and behind ``s_t`` on lane ``target`` (distance, index)."""
    on = (lane_j[:, None, :] == target[:, :, None]) & act_j[:, None, :] & ~self_mask
    rel = s_j[:, None, :] - s_t[:, :, None]
    ahead = torch.where(on & (rel > 0), rel, torch.full_like(rel, INF)).min(-1)
    behind = torch.where(on & (rel <= 0), -rel, torch.full_like(rel, INF)).min(-1)
    return ahead.values, ahead.indices, behind.values, behind.indices


def mobil_targets(traffic, cfg, lane_j: torch.Tensor, s_j: torch.Tensor, v_j: torch.Tensor, act_j: torch.Tensor,
                  v0_j: torch.Tensor, a_now: torch.Tensor, v0: torch.Tensor,
                  deciding: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The lane each NPC changes to (−1: stays) and its arc length there. ``*_j``: every vehicle
    (NPCs then the ego) as (B, V); ``a_now`` (B, M) the NPCs' IDM acceleration where they are,
    with their desired speeds ``v0`` (B, M) there (the limits and turns ahead applied)."""
    lc, L = cfg.lane_changes, traffic.lanes
    lane, s, v = traffic.lane, traffic.s, traffic.v
    B, M = lane.shape
    self_mask = torch.eye(M, M + 1, dtype=torch.bool, device=lane.device)[None]
    ok = deciding & traffic.active & ~traffic.routed & ~L.is_junction[lane] & \
        (L.length[lane] - s > lc.junction_clearance) & (s > 5.0) & (traffic.since_change >= lc.cooldown_s)
    best_gain = torch.full((B, M), lc.threshold, device=lane.device)
    best_lane = torch.full((B, M), -1, dtype=torch.long, device=lane.device)
    best_s = torch.zeros(B, M, device=lane.device)
    for side, bias in ((L.left, -lc.keep_right), (L.right, lc.keep_right)):
        target = side[lane]
        valid = ok & (target >= 0)
        target = target.clamp_min(0)
        s_t = s * L.length[target] / L.length[lane]
        d_ahead, i_ahead, d_behind, i_behind = _neighbours(target, s_t, lane_j, s_j, act_j, self_mask)
        gap_lead, gap_follow = d_ahead - cfg.car_length, d_behind - cfg.car_length
        v_lead, v_f = torch.gather(v_j, 1, i_ahead), torch.gather(v_j, 1, i_behind)
        v0_f = torch.gather(v0_j, 1, i_behind)
        a_there = idm_accel(cfg, v, v0, torch.where(d_ahead < INF, gap_lead, torch.full_like(gap_lead, INF)),
                            torch.where(d_ahead < INF, v_lead, v))
        has_follower = d_behind < INF
        a_f_after = idm_accel(cfg, v_f, v0_f, gap_follow, v)
        gap_f_before = torch.where(d_ahead < INF, d_ahead + d_behind - cfg.car_length, torch.full_like(d_ahead, INF))
        a_f_before = idm_accel(cfg, v_f, v0_f, gap_f_before, torch.where(d_ahead < INF, v_lead, v_f))
        safe = (gap_lead > 0) & (~has_follower | ((gap_follow > 0) & (a_f_after >= -lc.safe_decel)))
        gain = a_there - a_now + bias + lc.politeness * torch.where(has_follower, a_f_after - a_f_before,
                                                                    torch.zeros_like(v))
        take = valid & safe & (gain > best_gain)
        best_gain = torch.where(take, gain, best_gain)
        best_lane = torch.where(take, target, best_lane)
        best_s = torch.where(take, s_t, best_s)
    return best_lane, best_s
