"""Where on its route an episode ended: at a junction, on a bend or on a plain lane. A failure
count says how often a policy fails; the place says what it has not learnt (turns at junctions,
bends a lane follower must steer through, or traffic on a straight lane)."""
from __future__ import annotations

from typing import Any

#: the places, in report order ("" in a record: not known, e.g. an episode from before the field)
PLACES = ("junction", "bend", "lane")
JUNCTION_NEAR_M = 10.0  # m: within this of a turn's entry (or inside the junction) is "at the junction"
BEND_CURVATURE = 1.0 / 30.0  # 1/m: the route's mean curvature over the next 20 m, a bend sharper than r = 30 m


def ending_place(env: Any) -> str:
    """The place of a single-env town task's ego now (:data:`PLACES`): the route's next junction
    command within :data:`JUNCTION_NEAR_M`, else its curvature ahead (the ``curvature_ahead``
    label's), else a lane. "" for an env without a route."""
    base = env.unwrapped
    if not hasattr(base, "route") or not hasattr(base, "vehicle_ahead_on_route"):
        return ""
    from drivesim.dataset.labels import step_labels

    labels = step_labels(base)
    if int(labels["command"][0]) != 0 and float(labels["junction_distance"][0]) <= JUNCTION_NEAR_M:
        return "junction"
    return "bend" if abs(float(labels["curvature_ahead"][0])) >= BEND_CURVATURE else "lane"
