"""Evaluation results as tables (pandas): one row per episode, per cell, and the paper's layout.

The paper's Tables 7-8 put policies × towns in rows and Start 1-4 in columns, with the
maximum episode reward in each cell; the same layout serves route completion, collision-free
rate, driving score and lane invasions (means over a cell's episodes).
"""
from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, Mapping, Sequence

import pandas as pd

from drivesim.evaluation.rollout import ENDINGS, EpisodeResult

# the per-cell CSV: column -> (episode column, reduction)
CELL_COLUMNS = {
    "max_return": ("episode_return", "max"), "mean_return": ("episode_return", "mean"),
    "route_completion": ("route_completion", "mean"), "collision_free": ("collision_free", "mean"),
    "driving_score": ("driving_score", "mean"), "success": ("success", "mean"),
    "collisions_vehicle": ("collisions_vehicle", "mean"), "collisions_static": ("collisions_static", "mean"),
    "lane_invasions": ("lane_invasions", "mean"), "red_lights": ("red_lights", "mean"),
    "collisions_pedestrian": ("collisions_pedestrian", "mean"), "steps": ("steps", "sum"),
    **{f"ended_{name}": (f"ended_{name}", "mean") for name in ENDINGS},
}
GRID_SECTIONS = (
    ("Maximum episode reward (rows = towns, columns = start points)", "episode_return", "max"),
    ("Route completion (mean)", "route_completion", "mean"),
    ("Collision-free rate", "collision_free", "mean"),
    ("Driving score (mean)", "driving_score", "mean"),
    ("Lane invasions per episode (mean)", "lane_invasions", "mean"),
)

#: per-episode shares of steps that only some tasks report (``EpisodeResult.extra``):
#: (grid title, summary column); the summary weights each episode by its steps
EXTRA_SECTIONS = {
    "safe_band_fraction": ("Steps in the safe gap (Follow: 1-3 s moving, 2-15 m stopped; share of the episode's "
                           "steps)", "steps in the safe gap"),
    "too_close_fraction": ("Steps closer than the safe gap (Follow; share of the episode's steps)", "too close"),
    "too_far_fraction": ("Steps further than the safe gap (Follow; share of the episode's steps)", "too far"),
    "followed_safely": ("Followed safely (Follow: the lead kept to the end, no collision; share of episodes)",
                        "followed safely"),
}
#: the extras that are shares of an episode's steps: a cell's or a policy's share weights each
#: episode by its steps (the others, like ``followed_safely``, are per-episode rates)
STEP_SHARES = ("safe_band_fraction", "too_close_fraction", "too_far_fraction")


def _extras(df: pd.DataFrame) -> list[str]:
    return [k for k in EXTRA_SECTIONS if k in df.columns]


def episode_frame(results: Mapping[str, Sequence[EpisodeResult]]) -> pd.DataFrame:
    """One row per episode: ``policy`` plus every EpisodeResult field, its ``extra`` metrics and
    the ``collision_free`` / ``infraction_free`` flags."""
    rows = []
    for label, res in results.items():
        for r in res:
            row = {"policy": label, **{k: v for k, v in dataclasses.asdict(r).items() if k != "extra"}, **r.extra}
            row.update(collision_free=r.collision_free, infraction_free=r.infraction_free)
            row.update({f"ended_{name}": r.ended_by == name for name in ENDINGS})
            rows.append(row)
    return pd.DataFrame(rows)


def cell_table(results: Mapping[str, Sequence[EpisodeResult]]) -> pd.DataFrame:
    """One row per (policy, town, start) with the episode count and :data:`CELL_COLUMNS`."""
    df = episode_frame(results)
    if df.empty:
        return pd.DataFrame(columns=["policy", "town", "start", "episodes", *CELL_COLUMNS])
    shares = [k for k in _extras(df) if k in STEP_SHARES]
    df = df.assign(**{f"_{k}_steps": df[k] * df["steps"] for k in shares})
    g = df.groupby(["policy", "town", "start"], sort=False)
    columns = {**CELL_COLUMNS, **{k: (k, "mean") for k in _extras(df) if k not in STEP_SHARES},
               **{f"_{k}_steps": (f"_{k}_steps", "sum") for k in shares}}
    out = g.agg(episodes=("seed", "size"), **{k: (col, red) for k, (col, red) in columns.items()})
    for k in shares:  # the cell's share of all its steps, not the mean of its episodes' shares
        out[k] = out.pop(f"_{k}_steps") / out["steps"].clip(lower=1)
    out = out.astype({k: float for k in [*CELL_COLUMNS, *_extras(df)]}).reset_index()
    # policies and towns in the order they ran, starts ascending
    rank = {c: {v: i for i, v in enumerate(df[c].drop_duplicates())} for c in ("policy", "town")}
    order = out.assign(_p=out.policy.map(rank["policy"]), _t=out.town.map(rank["town"]))
    return out.loc[order.sort_values(["_p", "_t", "start"], kind="stable").index].reset_index(drop=True)


def grid_table(results: Mapping[str, Sequence[EpisodeResult]], towns: Sequence[str], starts: Sequence[int],
               value: str = "episode_return", reduce: str = "max") -> str:
    """Markdown: rows = policy × town, columns = Start 1..4, cell = ``reduce`` of ``value`` over
    the cell's episodes (a share of steps: weighted by the episodes' steps; "-" where it has none)."""
    df = episode_frame(results)
    head = "| policy | town | " + " | ".join(f"Start {s}" for s in starts) + " |"
    lines = [head, "|" + "---|" * (len(starts) + 2)]
    keys = ["policy", "town", "start"]
    if df.empty:
        cells = pd.Series(dtype=float)
    elif value in STEP_SHARES:  # the cell's share of all its steps
        cells = (df[value] * df["steps"]).groupby([df[k] for k in keys]).sum() / df.groupby(keys)["steps"].sum()
    else:
        cells = df.groupby(keys)[value].agg(reduce)
    for label in results:
        for town in towns:
            vals = [cells.get((label, town, s)) for s in starts]
            lines.append(f"| {label} | {town} | " + " | ".join("-" if v is None else f"{float(v):.2f}" for v in vals)
                         + " |")
    return "\n".join(lines)


def endings_text(shares: Mapping[str, float]) -> str:
    """``{"off_route": 0.5, "success": 0.3, ...}`` as "off route 50 %, success 30 %" (largest first, ties in
    :data:`ENDINGS` order)."""
    parts = sorted(((v, k) for k, v in shares.items() if v > 0), key=lambda vk: -vk[0])
    return ", ".join(f"{k.replace('_', ' ')} {v:.0%}" for v, k in parts) or "-"


def summary_table(results: Mapping[str, Sequence[EpisodeResult]]) -> str:
    """Markdown: per policy, episodes, mean route completion, collision-free and infraction-free
    rates, lane invasions per episode, driving score, return and what ended the episodes."""
    df = episode_frame(results)
    extras = _extras(df)
    lines = ["| policy | episodes | route completion | collision-free | infraction-free | lane invasions / episode "
             "| driving score | return | ended by |" + "".join(f" {EXTRA_SECTIONS[k][1]} |" for k in extras),
             "|---|---|---|---|---|---|---|---|---|" + "---|" * len(extras)]
    for label in results:
        d = df[df["policy"] == label]
        # an extra is the share of all the policy's steps, not the mean of the episodes' shares
        shares = "".join(f" {(d[k] * d.steps).sum() / max(d.steps.sum(), 1):.1%} |" if k in STEP_SHARES
                         else f" {d[k].mean():.1%} |" for k in extras)
        lines.append(f"| {label} | {len(d)} | {d.route_completion.mean():.1%} | {d.collision_free.mean():.0%} | "
                     f"{d.infraction_free.mean():.0%} | {d.lane_invasions.mean():.1f} | "
                     f"{d.driving_score.mean():.3f} | {d.episode_return.mean():.1f} | "
                     f"{endings_text({n: d[f'ended_{n}'].mean() for n in ENDINGS})} |" + shares)
    return "\n".join(lines)


def write_tables(results: Mapping[str, Sequence[EpisodeResult]], towns: Sequence[str], starts: Sequence[Any],
                 out: Path) -> tuple[Path, Path]:
    """``<out>.md`` (the paper's layout per metric, then the summary) and ``<out>.csv`` (one row per
    cell, :func:`cell_table`)."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    grid_starts = sorted({r.start for res in results.values() for r in res}) or list(starts)
    parts = []
    extras = _extras(episode_frame(results))
    for title, value, reduce in (*GRID_SECTIONS, *((EXTRA_SECTIONS[k][0], k, "mean") for k in extras)):
        parts += [f"## {title}", grid_table(results, towns, grid_starts, value, reduce)]
    parts += ["## Summary", summary_table(results)]
    md = out.with_suffix(".md")
    md.write_text("\n\n".join(parts) + "\n")
    path_csv = out.with_suffix(".csv")
    cell_table(results).to_csv(path_csv, index=False)
    return md, path_csv
