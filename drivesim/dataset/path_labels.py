"""Labels of the road ahead derived from a recorded episode: where the ego's own path lies 5, 10,
15 and 20 m of arc ahead, laterally, in its frame at each step.

The scalar labels (``lateral_error``, ``heading_error``, ``curvature_ahead``) say little of a bend
10-20 m ahead, which is where a driver starts to steer; the path ahead says it point by point
(the future waypoints TransFuser and LBC learn). An expert episode's path is the expert's, which
follows the route's lane, so the label is the road's course as the route takes it. The labels
are not recorded: they are the kinematic bicycle (:class:`~drivesim.world.vehicle.VehicleModel`)
run again over the recorded speeds and wheel angles, which is exact, so every dataset that
records the state's ``speed`` and ``steering`` has them. Only for episodes the expert drove
throughout: a DAgger episode's path is partly the learner's, not the road's.
"""
from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import numpy as np

#: arc lengths (m) ahead at which the path's lateral position is labelled
PATH_DISTANCES = (5, 10, 15, 20)
#: label name -> meaning, as :data:`drivesim.dataset.labels.LABELS`
PATH_LABELS = {f"path_lateral_{d}m": f"lateral position of the ego's own path {d} m of arc ahead, in its frame "
               "now, + left (m; derived from the recorded speed and steering, expert episodes only)"
               for d in PATH_DISTANCES}
#: the state entries the derivation reads
NEEDED_STATE = ("speed", "steering")


def derivable(meta: Mapping[str, Any]) -> bool:
    """Whether an episode of metadata ``meta`` has the path labels: driven by the expert throughout,
    with the speed and the wheel angle in its state."""
    layout = meta.get("state_layout", [])
    return all(n in layout for n in NEEDED_STATE) and meta.get("driver", "expert") == "expert" \
        and float(meta.get("expert_driven_fraction", 1.0)) == 1.0


def vehicle_of(meta: Mapping[str, Any]) -> tuple[float, float]:
    """``(dt, wheelbase)`` the episode was driven with (recorded since the labels exist; the
    vehicle's defaults for episodes recorded before, which every collection used)."""
    from drivesim.world.vehicle import VehicleConfig

    vehicle = meta.get("vehicle") or {}
    default = VehicleConfig()
    return float(vehicle.get("dt", default.dt)), float(vehicle.get("wheelbase", default.wheelbase))


def ego_poses(speed: np.ndarray, steering: np.ndarray, dt: float, wheelbase: float) -> np.ndarray:
    """(T, 3) ``x, y, yaw`` of the rear axle at each recorded step, from step 0's pose: each step's
    arc as the vehicle model drives it (:func:`~drivesim.world.vehicle.arc` of the mean of the two
    speeds at the later wheel angle)."""
    import torch

    from drivesim.world.vehicle import arc

    v = torch.as_tensor(np.asarray(speed, np.float64))
    dyaw, chord = arc(0.5 * (v[:-1] + v[1:]) * dt, torch.as_tensor(np.asarray(steering, np.float64))[1:], wheelbase)
    dyaw, chord = dyaw.numpy(), chord.numpy()
    yaw = np.concatenate([[0.0], np.cumsum(dyaw)])
    heading = yaw[:-1] + 0.5 * dyaw
    x = np.concatenate([[0.0], np.cumsum(chord * np.cos(heading))])
    y = np.concatenate([[0.0], np.cumsum(chord * np.sin(heading))])
    return np.stack([x, y, yaw], axis=1)


def path_lateral(poses: np.ndarray, distances: Sequence[float] = PATH_DISTANCES) -> np.ndarray:
    """(T, K) lateral position (+ left) of the path ``distances`` metres of arc ahead of each pose,
    in that pose's frame. Beyond the episode's last pose the path goes on straight along its heading."""
    xy, yaw = poses[:, :2], poses[:, 2]
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))])
    out = np.empty((len(poses), len(distances)), np.float64)
    last, last_yaw = xy[-1], yaw[-1]
    for k, d in enumerate(distances):
        want = arc + float(d)
        inside = want <= arc[-1]
        px = np.interp(want, arc, xy[:, 0])
        py = np.interp(want, arc, xy[:, 1])
        beyond = want - arc[-1]
        px = np.where(inside, px, last[0] + beyond * math.cos(last_yaw))
        py = np.where(inside, py, last[1] + beyond * math.sin(last_yaw))
        dx, dy = px - xy[:, 0], py - xy[:, 1]
        out[:, k] = -np.sin(yaw) * dx + np.cos(yaw) * dy
    return out


def path_labels(state: np.ndarray, meta: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """The :data:`PATH_LABELS` of one episode (float32 (T,) each), or none where not
    :func:`derivable`. ``state``: the episode's recorded state, laid out as ``meta`` names it."""
    if not derivable(meta) or len(state) == 0:
        return {}
    layout = list(meta["state_layout"])
    dt, wheelbase = vehicle_of(meta)
    poses = ego_poses(state[:, layout.index("speed")], state[:, layout.index("steering")], dt, wheelbase)
    lateral = path_lateral(poses).astype(np.float32)
    return {name: lateral[:, k] for k, name in enumerate(PATH_LABELS)}
