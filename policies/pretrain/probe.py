"""A BC model's offline errors on the expert frames of a dataset, by driving situation.

Driving a suite says *that* a policy fails; this says what it misreads where. On the expert's own
frames (no compounding error), the action and the auxiliary perception heads are compared with
the labels on straight road, on bends (the curvature ahead sharper than the ending places' bend
radius), where the expert steers hard, in junction turns, where it brakes and where it pulls away
from standstill. Run on the model's own validation episodes and on a validation-split dataset, it
shows which errors grow in towns the model never saw: a steering ratio below 1 on bends is a policy
that under-steers them; a curvature ratio below 1 is one that does not see how sharp they are; a
pedal sign that is often wrong at standing starts is one that stays put.
"""
from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from drivesim.evaluation.places import BEND_CURVATURE
from drivesim.roads.route_tracker import COMMANDS
from policies.pretrain.driving import DrivingDataset
from policies.pretrain.driving_model import DrivingModel
from policies.pretrain.driving_train import predictions

STRAIGHT_CURVATURE = 0.01  # 1/m: below it a follow frame counts as straight road (r > 100 m)
SHARP_STEER = 0.5  # |expert steering| above it: a hard-steering frame
SIGNED_STEER = 0.1  # |expert steering| above it: a frame whose steering sign is counted
SIGNED_PEDAL = 0.2  # |expert pedal| above it: a frame whose pedal sign is counted; below -it, braking
STANDSTILL_SPEED = 0.5  # m/s: below it with the expert's pedal down, a standing start
TURNS = tuple(COMMANDS.index(c) for c in ("left", "right"))
#: the path head the probe reads (a bend 15 m ahead: where the expert has begun to steer)
PATH_PROBED = "path_lateral_15m"
#: where the magnitude ratios mean something (on straight road both magnitudes are near zero)
RATIO_SITUATIONS = ("follow, bend", "follow, hard steering", "turn")


def situations(labels: Mapping[str, np.ndarray], action: np.ndarray) -> dict[str, np.ndarray]:
    """situation -> frame mask: all, follow on straight road, follow on a bend, follow with hard
    steering, a left or right turn, the expert braking, the expert pulling away from standstill
    (where a BC that has learnt "slow stays slow", the inertia problem, stays put); with a
    ``light_red`` label also standing at a red light (the expert holds) and the standing starts
    without one (it goes): a model that holds on both has not read the light."""
    command, curvature = labels["command"], np.abs(labels["curvature_ahead"])
    follow = command == COMMANDS.index("follow")
    lights = {}
    if "light_red" in labels:  # data that records the light: does the model hold at red and go on green?
        standing = labels["speed"] < STANDSTILL_SPEED
        red, goes = labels["light_red"] > 0.5, action[:, 1] > SIGNED_PEDAL
        lights = {"standing at a red light": standing & red, "standing start, no red light": standing & ~red & goes}
    return {"all": np.ones(len(command), bool),
            "follow, straight": follow & (curvature < STRAIGHT_CURVATURE),
            "follow, bend": follow & (curvature > BEND_CURVATURE),
            "follow, hard steering": follow & (np.abs(action[:, 0]) > SHARP_STEER),
            "turn": np.isin(command, TURNS),
            "expert brakes": action[:, 1] < -SIGNED_PEDAL,
            "standing start": (labels["speed"] < STANDSTILL_SPEED) & (action[:, 1] > SIGNED_PEDAL), **lights}


def _sign_share(predicted: np.ndarray, expert: np.ndarray, threshold: float) -> float | None:
    """The share of the frames where |expert| > threshold whose predicted sign is the expert's."""
    counted = np.abs(expert) > threshold
    return float(np.mean(np.sign(predicted[counted]) == np.sign(expert[counted]))) if counted.any() else None


def _ratio(predicted: np.ndarray, true: np.ndarray) -> float | None:
    scale = float(np.abs(true).mean())
    return float(np.abs(predicted).mean()) / scale if scale > 1e-6 else None


def probe(model: DrivingModel, ds: DrivingDataset) -> dict[str, dict[str, Any]]:
    """situation -> {frames, steer_mae, pedal_mae, steer_ratio (mean |predicted| / mean |expert|
    steering, in :data:`RATIO_SITUATIONS`), steer_sign (share of the frames steering harder than
    :data:`SIGNED_STEER` whose sign is the expert's), pedal_sign (the same for the pedal beyond
    :data:`SIGNED_PEDAL`: braking when the expert brakes, pulling away when it does), and per aux
    label its MAE, with curvature_ratio and path_ratio as steer_ratio for the curvature ahead and
    the path 15 m ahead}."""
    action = ds.action.numpy()
    labels = {k: v.numpy() for k, v in ds.labels.items()}
    predicted, aux = predictions(model, ds)
    out: dict[str, dict[str, Any]] = {}
    for name, mask in situations(labels, action).items():
        n = int(mask.sum())
        row: dict[str, Any] = {"frames": n}
        if n:
            steer, expert = predicted[mask, 0], action[mask, 0]
            pedal, expert_pedal = predicted[mask, 1], action[mask, 1]
            row.update(steer_mae=float(np.abs(steer - expert).mean()),
                       pedal_mae=float(np.abs(pedal - expert_pedal).mean()),
                       steer_ratio=_ratio(steer, expert) if name in RATIO_SITUATIONS else None,
                       steer_sign=_sign_share(steer, expert, SIGNED_STEER),
                       pedal_sign=_sign_share(pedal, expert_pedal, SIGNED_PEDAL))
            for k, v in aux.items():
                row[f"{k}_mae"] = float(np.abs(v[mask] - labels[k][mask]).mean())
            if "curvature_ahead" in aux and name in RATIO_SITUATIONS:
                row["curvature_ratio"] = _ratio(aux["curvature_ahead"][mask], labels["curvature_ahead"][mask])
            if PATH_PROBED in aux and name in RATIO_SITUATIONS:
                row["path_ratio"] = _ratio(aux[PATH_PROBED][mask], labels[PATH_PROBED][mask])
        out[name] = row
    return out


COLUMNS = (("frames", "frames", "{}"), ("steer_mae", "steer MAE", "{:.3f}"),
           ("steer_ratio", "steering ratio (predicted / expert)", "{:.2f}"),
           ("steer_sign", "steering sign right", "{:.2f}"), ("pedal_mae", "pedal MAE", "{:.3f}"),
           ("pedal_sign", "pedal sign right", "{:.2f}"),
           ("curvature_ahead_mae", "curvature MAE (1/m)", "{:.4f}"),
           ("curvature_ratio", "curvature ratio (predicted / true)", "{:.2f}"),
           ("lateral_error_mae", "lateral MAE (m)", "{:.3f}"), ("heading_error_mae", "heading MAE (rad)", "{:.3f}"),
           (f"{PATH_PROBED}_mae", "path at 15 m MAE (m)", "{:.2f}"),
           ("path_ratio", "path at 15 m ratio (predicted / true)", "{:.2f}"),
           ("light_red_mae", "red-light MAE", "{:.2f}"))


def markdown(results: Mapping[str, dict[str, dict[str, Any]]]) -> str:
    """One table per dataset: a row per situation."""
    lines = []
    for data, table in results.items():
        lines += [f"## {data}", "", "| situation | " + " | ".join(h for _, h, _ in COLUMNS) + " |",
                  "|---|" + "---|" * len(COLUMNS)]
        for situation, row in table.items():
            cells = [fmt.format(row[k]) if row.get(k) is not None else "–" for k, _, fmt in COLUMNS]
            lines.append(f"| {situation} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)
