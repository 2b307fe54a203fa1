"""Per-step ground-truth labels recorded beside the sensors: what a driving model should be able
to read off its sensors (the auxiliary targets of pretraining)."""
from __future__ import annotations

from typing import Any

import torch

from drivesim.roads.geometry import angle_difference
from drivesim.world.vehicle import SPEED

#: label name -> meaning (units); all float32 except ``command`` (int64, an index of COMMANDS).
#: :func:`step_labels` gives all but ``target_speed``, which the collection takes from the expert itself
LABELS = {
    "lateral_error": "signed offset from the route, + left (m)",
    "heading_error": "ego yaw - lane heading, wrapped (rad)",
    "speed": "ego speed (m/s)",
    "command": "high-level command at the next junction (index of drivesim.roads.route_tracker.COMMANDS)",
    "junction_distance": "distance to the next junction's entry, capped at the command horizon (m)",
    "lead_distance": "bumper-to-bumper gap to the vehicle ahead on the route, capped at LEAD_RANGE (m)",
    "lead_relative_speed": "lead speed - ego speed, 0 without a lead (m/s)",
    "curvature_ahead": "signed mean route curvature over the next CURVATURE_HORIZON metres, + left (1/m)",
    "light_red": "1 where the ego's approach shows red or amber with its stop line up to COMMAND_HORIZON ahead, else 0",
    "target_speed": "the expert's target speed, which its pedal steers towards (m/s; drivesim.expert.ScriptedExpert.plan)",
}
LEAD_RANGE = 80.0  # m: the range the env searches for a vehicle ahead
CURVATURE_HORIZON = 20.0  # m
COMMAND_HORIZON = 50.0  # m: as the state sensor's default command_horizon_m


def step_labels(env: Any, command_horizon: float = COMMAND_HORIZON) -> dict[str, torch.Tensor]:
    """The labels (B,) of the env's current state (a DriveSim town task env, unwrapped)."""
    m, route = env.m, env.route
    speed = env.vehicle.state[:, SPEED]
    command, junction = route.command(command_horizon)
    gap, v_lead = env.vehicle_ahead_on_route()
    has_lead = gap < LEAD_RANGE
    ahead = torch.minimum(route.s + CURVATURE_HORIZON, route.length - 2.5)
    turn = angle_difference(route.heading_at(ahead[:, None])[:, 0], route.heading_at(route.s[:, None])[:, 0])
    curvature = turn / (ahead - route.s).clamp_min(1.0)
    return {"lateral_error": m["lateral_error"].float(), "heading_error": m["heading_error"].float(),
            "speed": speed.float(), "command": command.long(), "junction_distance": junction.float(),
            "lead_distance": gap.clamp(max=LEAD_RANGE).float(),
            "lead_relative_speed": torch.where(has_lead, v_lead - speed, torch.zeros_like(speed)).float(),
            "curvature_ahead": curvature.float(), "light_red": _light_red(env, command_horizon)}


def _light_red(env: Any, horizon: float) -> torch.Tensor:
    """(B,) the ``light_red`` label: what the camera must read for the BC not to learn "standing
    still: stay" (a red light stops the expert; the same place on green does not)."""
    lights = getattr(env, "lights", None)
    if lights is None:
        return torch.zeros(env.num_envs, device=env.device)
    return lights.red_ahead(env._ego_lane, env._ego_s, env.vehicle_cfg.length / 2, horizon).float()
