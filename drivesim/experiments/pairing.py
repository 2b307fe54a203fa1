"""Two suite evaluations of one suite, paired episode by episode: the same route and the same
traffic seed on both sides.

A pilot that changes one thing in a recipe is judged against its baseline on the same episodes,
so route and traffic difficulty cancel. The tests here take the suite's *routes* as their units
(each route's difference is the mean over its paired traffic seeds): the episodes of one route
are not independent draws. With one model on each side, they speak of these two models only,
never of the spread over training seeds; a recipe's claim needs a grid over seeds.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from drivesim.evaluation.suite_report import INFRACTIONS, totals
from drivesim.evaluation.suite_run import read_episodes
from drivesim.experiments.stats import permutation_test, sign_test

#: the per-episode scores the pairing compares
METRICS = ("driving_score", "route_completion")


@dataclass(frozen=True)
class Side:
    """One side of a pairing: a suite evaluation folder and one policy label in it."""

    folder: Path
    label: str
    suite: tuple[str, int, str]  # (name, version, SHA-256) from the folder's run.json
    source: dict[str, Any]
    records: dict[tuple[str, int], dict[str, Any]]  # (route id, traffic seed) -> episode record


def load_side(spec: str) -> Side:
    """``DIR`` or ``DIR:LABEL``: a ``drivesim-eval --suite`` output folder and the policy in it
    (the label may be left out when the folder holds one policy). Raises ValueError naming what
    is wrong."""
    folder, label = spec, ""
    if ":" in spec and not Path(spec).exists():
        folder, _, label = spec.rpartition(":")
    path = Path(folder)
    run = path / "run.json"
    if not run.is_file():
        raise ValueError(f"{spec}: not a suite evaluation folder (no run.json in {path})")
    try:
        header = json.loads(run.read_text())
        suite = (str(header["suite"]), int(header["version"]), str(header["suite_sha256"]))
        policies = dict(header["policies"])
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as e:
        raise ValueError(f"{run}: not a suite evaluation's run.json ({e})") from None
    if not label:
        if len(policies) != 1:
            raise ValueError(f"{spec}: holds policies {sorted(policies)}; name one as {folder}:LABEL")
        label = next(iter(policies))
    if label not in policies:
        raise ValueError(f"{spec}: no policy {label!r} (it holds {sorted(policies)})")
    records = {(r["route_id"], int(r["traffic_seed"])): r for r in read_episodes(path) if r["policy"] == label}
    return Side(path, label, suite, dict(policies[label]), records)


def check_pairable(base: Side, candidate: Side) -> list[tuple[str, int]]:
    """The (route, traffic seed) keys both sides drove, in order; ValueError when the suites
    differ or no episode pairs."""
    if base.suite != candidate.suite:
        (name, version, sha), (other, other_version, other_sha) = base.suite, candidate.suite
        raise ValueError(f"the two sides ran different suites: {name}@{version} ({sha[:12]}) and "
                         f"{other}@{other_version} ({other_sha[:12]})")
    keys = sorted(set(base.records) & set(candidate.records))
    if not keys:
        raise ValueError(f"{base.folder} and {candidate.folder}: no episode (route, traffic seed) in common")
    return keys


def route_differences(base: Side, candidate: Side, keys: Sequence[tuple[str, int]], metric: str
                      ) -> dict[str, float]:
    """route id -> mean over its paired traffic seeds of (candidate - base) ``metric``."""
    by_route: dict[str, list[float]] = {}
    for key in keys:
        by_route.setdefault(key[0], []).append(float(candidate.records[key][metric]) - float(base.records[key][metric]))
    return {route: float(np.mean(d)) for route, d in by_route.items()}


def pair(base: Side, candidate: Side) -> dict[str, Any]:
    """The pairing's figures: per metric the two means over the paired episodes, the mean
    difference, routes up / down, the sign test and the sign-flip permutation test over routes;
    both sides' totals (infractions per km, endings, failure places) over the same episodes."""
    keys = check_pairable(base, candidate)
    out: dict[str, Any] = {"suite": list(base.suite), "episodes": len(keys),
                           "routes": len({k[0] for k in keys}),
                           "unpaired": {"base": len(base.records) - len(keys),
                                        "candidate": len(candidate.records) - len(keys)},
                           "metrics": {}}
    for metric in METRICS:
        diffs = route_differences(base, candidate, keys, metric)
        up, down, p_sign = sign_test(list(diffs.values()))
        out["metrics"][metric] = {
            "base": float(np.mean([base.records[k][metric] for k in keys])),
            "candidate": float(np.mean([candidate.records[k][metric] for k in keys])),
            "difference": float(np.mean(list(diffs.values()))),
            "routes_up": up, "routes_down": down, "sign_p": p_sign,
            "permutation_p": permutation_test(list(diffs.values())), "by_route": diffs}
    out["totals"] = {"base": totals([base.records[k] for k in keys]),
                     "candidate": totals([candidate.records[k] for k in keys])}
    return out


def _num(x: float | None, digits: int = 3) -> str:
    return "–" if x is None else f"{x:.{digits}f}"


def markdown(base: Side, candidate: Side, result: dict[str, Any]) -> str:
    """The pairing as a Markdown page."""
    name, version, sha = result["suite"]
    sha_of = {side: (s.source.get("sha256") or "")[:16] for side, s in (("base", base), ("candidate", candidate))}
    lines = [f"# `{candidate.label}` against `{base.label}` on `{name}@{version}`", "",
             f"Suite SHA-256 `{sha[:16]}`. Paired: {result['episodes']} episodes on {result['routes']} routes "
             f"(same route, same traffic seed); left out, driven by one side only: "
             f"{result['unpaired']['base']} of the base, {result['unpaired']['candidate']} of the candidate.", "",
             f"- base `{base.label}`: {base.source.get('source')} (SHA-256 `{sha_of['base']}`), `{base.folder}`",
             f"- candidate `{candidate.label}`: {candidate.source.get('source')} (SHA-256 `{sha_of['candidate']}`), "
             f"`{candidate.folder}`", "",
             "| metric | base | candidate | difference | routes up / down | sign test p | permutation p |",
             "|---|---|---|---|---|---|---|"]
    for metric, m in result["metrics"].items():
        lines.append(f"| {metric} | {_num(m['base'])} | {_num(m['candidate'])} | {m['difference']:+.3f} | "
                     f"{m['routes_up']} / {m['routes_down']} | {m['sign_p']:.3g} | {m['permutation_p']:.3g} |")
    lines += ["", "The tests' units are the routes (each the mean over its paired traffic seeds). One model on "
              "each side: they say nothing about the spread over training seeds.", "",
              "| per km driven | base | candidate |", "|---|---|---|"]
    tb, tc = result["totals"]["base"], result["totals"]["candidate"]
    lines.append(f"| km driven | {tb['km_driven']:.2f} | {tc['km_driven']:.2f} |")
    for name_ in INFRACTIONS:
        lines.append(f"| {name_} | {_num(tb['per_km'][name_], 2)} | {_num(tc['per_km'][name_], 2)} |")
    lines += ["", "| ended by | base | candidate |", "|---|---|---|"]
    for ending in sorted(set(tb["endings"]) | set(tc["endings"])):
        lines.append(f"| {ending} | {tb['endings'].get(ending, 0)} | {tc['endings'].get(ending, 0)} |")
    places = sorted(set(tb["failures_at"]) | set(tc["failures_at"]))
    lines += ["", "| failed episodes ended | base | candidate |", "|---|---|---|"]
    for place in places:
        lines.append(f"| {place} | {sum(tb['failures_at'].get(place, {}).values())} | "
                     f"{sum(tc['failures_at'].get(place, {}).values())} |")
    lines += ["", "| route | " + " | ".join(f"{m} difference" for m in result["metrics"]) + " |",
              "|---|" + "---|" * len(result["metrics"])]
    for route in sorted(next(iter(result["metrics"].values()))["by_route"]):
        lines.append(f"| {route} | " + " | ".join(f"{m['by_route'][route]:+.3f}" for m in result["metrics"].values())
                     + " |")
    return "\n".join(lines) + "\n"
