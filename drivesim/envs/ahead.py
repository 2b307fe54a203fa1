"""What lies ahead of the ego on its route: the nearest vehicle, or a junction held by crossing
traffic (read by the scripted expert and the dataset labels)."""
from __future__ import annotations

from typing import Any

import torch

from scenes.scenery import CAR_HALF


def vehicle_ahead_on_route(env: Any, corridor: float = 2.6) -> tuple[torch.Tensor, torch.Tensor]:
    """Bumper-to-bumper gap (m) and speed of the nearest active NPC ahead within ``corridor`` m of
    the ego's route (1e3 m and 0 when none); a junction ahead held by crossing traffic counts
    as a standing vehicle at the stop line."""
    ego_s = env.route.s
    view = env.npc_view
    nxy = view["xy"]
    if nxy.shape[1] == 0:
        return torch.full_like(ego_s, 1e3), torch.zeros_like(ego_s)
    ns, nlat = env.route.project(nxy, ego_s, ego_s + 80.0)
    # a car past the route's end projects onto the end point, with its offset from the last
    # segment's line as "lateral": that is no car on the route (it made a phantom standing
    # leader at the end of a route that runs into a junction, which the car there waits for)
    on_route = ns < env.route.length[:, None] - 1e-3
    ahead = view["active"] & on_route & (nlat.abs() < corridor) & (ns > ego_s[:, None]) & \
        (ns - ego_s[:, None] < 80.0)
    gap = torch.where(ahead, ns - ego_s[:, None] - env.vehicle_cfg.length / 2 - float(CAR_HALF[0]),
                      torch.full_like(ns, 1e3))
    gap, k = gap.min(1)
    v_lead = torch.gather(view["v"], 1, k[:, None])[:, 0]
    # a junction ahead held by crossing traffic: a standing obstacle at the stop line
    L, lane = env.lane_tensors, env._ego_lane
    node_ahead = L.node[L.succ[lane, 0].clamp_min(0)]
    npc_lane = view["lane"]
    crossing = view["active"] & L.is_junction[npc_lane] & (L.node[npc_lane] == node_ahead[:, None]) \
        & (L.pred[npc_lane] != lane[:, None])
    held = ~L.is_junction[lane] & crossing.any(1)
    stop_gap = L.length[lane] - env._ego_s - env.vehicle_cfg.length / 2 - 0.5
    use = held & (stop_gap < gap) & (stop_gap > -1.0)
    return torch.where(use, stop_gap, gap), torch.where(use, torch.zeros_like(v_lead), v_lead)
