"""A suite run's figures, as the CARLA leaderboard reports them: driving score, route completion
and infraction penalty per route and in total, each infraction per km driven, and what ended
each route. Totals are over every episode (each route has the same traffic seeds, so this is
the leaderboard's mean over routes) and over the routes in held-out weathers alone."""
from __future__ import annotations

import csv
import json
from collections import Counter
from pathlib import Path
from typing import Any, Iterable

from drivesim.envs.town_env import PENALTY_STATIC, PENALTY_VEHICLE
from drivesim.evaluation.places import BEND_CURVATURE, JUNCTION_NEAR_M, PLACES
from drivesim.evaluation.rollout import ENDINGS
from drivesim.evaluation.suite import Suite
from drivesim.world.pedestrians import PENALTY_PEDESTRIAN
from drivesim.world.traffic_lights import PENALTY_RED_LIGHT

#: infraction → how it is counted from an episode record (counts; the episode-ending ones are 0/1)
INFRACTIONS = {
    "collisions_pedestrian": lambda r: r["collisions_pedestrian"],
    "collisions_vehicle": lambda r: r["collisions_vehicle"],
    "collisions_layout": lambda r: r["collisions_static"],
    "red_light": lambda r: r["red_lights"],
    "off_road": lambda r: int(r["ended_by"] == "off_road"),
    "route_deviation": lambda r: int(r["ended_by"] == "off_route"),
    "agent_blocked": lambda r: int(r["ended_by"] == "blocked"),
    "route_timeout": lambda r: int(r["ended_by"] == "timeout"),
}


PLACE_HEADERS = {"junction": "at a junction", "bend": "on a bend", "lane": "on a lane"}


def infraction_penalty(r: dict[str, Any]) -> float:
    """The leaderboard's product of per-infraction factors (what multiplies route completion)."""
    return (PENALTY_PEDESTRIAN ** r["collisions_pedestrian"] * PENALTY_VEHICLE ** r["collisions_vehicle"]
            * PENALTY_STATIC ** r["collisions_static"] * PENALTY_RED_LIGHT ** r["red_lights"])


def totals(records: list[dict[str, Any]]) -> dict[str, Any]:
    """Means of the scores, infractions per km driven, and the endings of ``records``."""
    n = len(records)
    if n == 0:
        return {"episodes": 0}
    km = sum(r["route_completion"] * r["route_length_m"] for r in records) / 1000.0
    out: dict[str, Any] = {
        "episodes": n,
        "driving_score": sum(r["driving_score"] for r in records) / n,
        "route_completion": sum(r["route_completion"] for r in records) / n,
        "infraction_penalty": sum(infraction_penalty(r) for r in records) / n,
        "km_driven": km,
        "per_km": {name: (sum(count(r) for r in records) / km if km > 0 else None)
                   for name, count in INFRACTIONS.items()},
        "endings": {e: c for e, c in Counter(r["ended_by"] for r in records).items()},
        "failures_at": failures_at(records),
    }
    return out


def failures_at(records: list[dict[str, Any]]) -> dict[str, dict[str, int]]:
    """place → ending → count of the episodes that did not succeed, by where they ended
    (:data:`PLACES`; "unknown" for records from before the field)."""
    out: dict[str, dict[str, int]] = {}
    for r in records:
        if r["ended_by"] != "success":
            place = r.get("ended_at") or "unknown"
            out.setdefault(place, {})
            out[place][r["ended_by"]] = out[place].get(r["ended_by"], 0) + 1
    return out


def summarise(suite: Suite, records: Iterable[dict[str, Any]], labels: list[str],
              seen: dict[str, dict[str, list[str]]] | None = None) -> dict[str, Any]:
    """Per policy: totals over all routes, the held-out-weather routes, the training-weather ones
    and (where ``seen`` names routes a policy's training saw) the routes held out for it; per route."""
    records, seen = list(records), seen or {}
    expected = len(suite.routes) * len(suite.traffic_seeds)
    out: dict[str, Any] = {"suite": suite.label, "suite_sha256": suite.sha256, "policies": {}}
    for label in labels:
        mine = [r for r in records if r["policy"] == label]
        routes = {route.id: totals([r for r in mine if r["route_id"] == route.id]) for route in suite.routes}
        out["policies"][label] = {
            "complete": len(mine) == expected, "episodes": len(mine), "expected": expected,
            "total": totals(mine), "held_out_weather": totals([r for r in mine if r["held_out_weather"]]),
            "seen_weather": totals([r for r in mine if not r["held_out_weather"]]), "routes": routes,
            "not_held_out": seen.get(label, {})}
        unknown = any("unknown" in why for why in seen.get(label, {}).values())
        if seen.get(label) and not unknown:
            out["policies"][label]["held_out_routes"] = totals([r for r in mine if r["route_id"] not in seen[label]])
    return out


def _f(x: float | None, digits: int = 3) -> str:
    return "—" if x is None else f"{x:.{digits}f}"


def _endings(endings: dict[str, int]) -> str:
    return ", ".join(f"{e} {endings[e]}" for e in ENDINGS if e in endings)


def markdown(suite: Suite, summary: dict[str, Any], header: list[str]) -> str:
    """The report: header lines (provenance), totals, infractions per km, then per-route rows."""
    lines = [f"# Suite {suite.label}", "", *header, ""]
    lines += ["| policy | episodes | driving score | route completion | infraction penalty | km driven | endings |",
              "|---|---|---|---|---|---|---|"]
    for label, p in summary["policies"].items():
        for part, name in (("total", "all routes"), ("held_out_routes", "routes held out for it"),
                           ("held_out_weather", "held-out weathers"), ("seen_weather", "training weathers")):
            t = p.get(part, {"episodes": 0})
            if not t["episodes"]:
                continue
            flag = "" if p["complete"] or part != "total" else f" (PARTIAL: {p['episodes']} of {p['expected']})"
            lines.append(f"| {label}: {name}{flag} | {t['episodes']} | {_f(t['driving_score'])} | "
                         f"{_f(t['route_completion'])} | {_f(t['infraction_penalty'])} | {t['km_driven']:.2f} | "
                         f"{_endings(t['endings'])} |")
    lines += ["", "Infractions per km driven (all routes):", "",
              "| policy | " + " | ".join(INFRACTIONS) + " |", "|---|" + "---|" * len(INFRACTIONS)]
    for label, p in summary["policies"].items():
        per_km = p["total"].get("per_km", {})
        lines.append(f"| {label} | " + " | ".join(_f(per_km.get(k), 2) for k in INFRACTIONS) + " |")
    lines += ["", "Where the failed episodes ended (all routes; a junction within "
              f"{JUNCTION_NEAR_M:.0f} m, a bend sharper than r = {1 / BEND_CURVATURE:.0f} m, else a lane):", "",
              "| policy | " + " | ".join(PLACE_HEADERS[place] for place in PLACES) + " | not recorded |",
              "|---|" + "---|" * (len(PLACES) + 1)]
    for label, p in summary["policies"].items():
        at = p["total"].get("failures_at", {})
        cells = [f"{sum(at[k].values())} ({_endings(at[k])})" if k in at else "0" for k in (*PLACES, "unknown")]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    lines += ["", "Per route (means over the traffic seeds):", "",
              "| route | town | weather | length m | " + " | ".join(f"{label} DS / RC" for label in summary["policies"])
              + " |", "|---|---|---|---|" + "---|" * len(summary["policies"])]
    for route in suite.routes:
        held = " (held out)" if route.weather in suite.held_out_weathers else ""
        cells = []
        for p in summary["policies"].values():
            t = p["routes"][route.id]
            cells.append(f"{_f(t['driving_score'], 2)} / {_f(t['route_completion'], 2)} ({_endings(t['endings'])})"
                         if t["episodes"] else "—")
        lines.append(f"| {route.id} | {route.town} | {route.weather}{held} | {route.length_m:.0f} | "
                     + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_report(out: Path, suite: Suite, records: list[dict[str, Any]], labels: list[str],
                 header: list[str], seen: dict[str, dict[str, list[str]]] | None = None) -> dict[str, Any]:
    """``report.md``, ``summary.json`` and ``episodes.csv`` in ``out``; returns the summary."""
    summary = summarise(suite, records, labels, seen)
    (out / "report.md").write_text(markdown(suite, summary, header))
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    keys = ["policy", "route_id", "traffic_seed", "town", "weather", "held_out_weather", "route_length_m",
            "driving_score", "route_completion", "ended_by", "ended_at", "steps", "collisions_pedestrian", "collisions_vehicle",
            "collisions_static", "red_lights", "lane_invasions"]
    with (out / "episodes.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, keys, extrasaction="ignore")
        w.writeheader()
        for r in sorted(records, key=lambda r: (r["policy"], r["route_id"], r["traffic_seed"])):
            values = {k: r.get(k, "") for k in keys}  # ended_at: "" in records from before it
            w.writerow({k: (f"{v:.4f}" if isinstance(v, float) else v) for k, v in values.items()})
    return summary


def suite_cells(records: Iterable[dict[str, Any]]) -> Any:
    """The episodes as drivesim-eval's cell table (``eval.csv``): one row per policy × route, the
    route's town as ``town`` and its id as ``start`` (a string, where a towns × starts table has
    1-4), each route's traffic seeds its ``episodes``: the file a grid's ledger records per run."""
    import dataclasses

    from drivesim.evaluation.rollout import EpisodeResult
    from drivesim.evaluation.tables import cell_table

    names = {f.name for f in dataclasses.fields(EpisodeResult)} - {"town", "start", "seed"}
    results: dict[str, list[EpisodeResult]] = {}
    for r in records:
        fields = {k: r[k] for k in names if k in r}
        results.setdefault(r["policy"], []).append(
            EpisodeResult(town=r["town"], start=r["route_id"], seed=r["traffic_seed"], **fields))
    return cell_table(results)

