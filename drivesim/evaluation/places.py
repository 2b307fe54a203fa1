"""Where on its route an episode ended: at a junction, on a bend or on a plain lane. A failure
count says how often a policy fails; the place says what it has not learnt (turns at junctions,
bends a lane follower must steer through, or traffic on a straight road)."""
from __future__ import annotations

from typing import Any

#: the places, in report order ("" in a record: not known, e.g. an episode from before the field)
PLACES = ("junction", "bend", "lane")
JUNCTION_NEAR_M = 10.0  # m: within this of a turn's entry (or inside the junction) is "at the junction"
BEND_CURVATURE = 1.0 / 30.0  # 1/m: a bend turns sharper than r = 30 m over one of the 10 m stretches ...
BEND_WINDOW_M = (15.0, 25.0)  # ... of the route from 15 m behind the ego to 25 m ahead (a car that left the
# road on a bend's far side is still on that bend); 10 m stretches so a lane's small kinks are no bend
STRETCH_M = 10.0


def ending_place(env: Any) -> str:
    """The place of a single-env town task's ego now (:data:`PLACES`): a junction command within
    :data:`JUNCTION_NEAR_M` (or inside it), else the route's sharpest curvature around the ego
    (:func:`sharpest_curvature`) against :data:`BEND_CURVATURE`, else a lane. "" without a route."""
    route = getattr(env.unwrapped, "route", None)
    if route is None or not hasattr(route, "command"):
        return ""
    from drivesim.dataset.labels import COMMAND_HORIZON

    command, distance = route.command(COMMAND_HORIZON)
    if int(command[0]) != 0 and float(distance[0]) <= JUNCTION_NEAR_M:
        return "junction"
    return "bend" if sharpest_curvature(route) >= BEND_CURVATURE else "lane"


def sharpest_curvature(route: Any) -> float:
    """Env 0's largest |curvature| over the :data:`STRETCH_M` stretches of its route that tile
    :data:`BEND_WINDOW_M` around its position (the route's own ``curvature_profile``)."""
    behind, ahead = BEND_WINDOW_M
    start = (route.s - behind).clamp_min(2.5)
    _, curvature = route.curvature_profile(start, behind + ahead, samples=round((behind + ahead) / STRETCH_M))
    return float(curvature[0].max())
