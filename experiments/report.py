"""A grid's tables: per cell and variant the mean over training seeds with its bootstrap interval,
in the paper's layout (rows variant × town, columns Start 1–4, training cells marked), and the
paired comparison of every variant with the first one on the same cells."""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import pandas as pd

from drivesim.evaluation.rollout import ENDINGS
from drivesim.evaluation.tables import endings_text
from experiments.config import GridConfig
from experiments.curves import write_curves
from experiments import ledger
from experiments.ledger import git_commit, prepare_history
from experiments.runner import (outputs, plan, prepare_commands, run_seconds, run_state, step_commands,
                                step_seconds)
from experiments.stats import bootstrap_mean, interquartile_mean, paired_difference, probability_of_improvement
from scenes.route_summary import route_rows

NEGLIGIBLE = 0.01  # a difference smaller than this is not worth a claim, whatever its interval
METRICS = {"route_completion": "route completion", "collision_free": "collision-free rate",
           "driving_score": "driving score", "max_return": "maximum episode reward",
           # Follow's: the share of an episode's steps in the safe gap (1-3 s moving, 2-15 m stopped)
           "safe_band_fraction": "steps in the safe gap (Follow)"}


def collect(grid: GridConfig) -> pd.DataFrame:
    """One row per finished run × cell: variant, seed, town, start, the metrics and, where the run's
    evaluation recorded them, the shares of its episodes each ending ended (``ended_<name>``)."""
    frames = []
    for run in plan(grid):
        path = outputs(grid, run)["eval"]
        if run_state(grid, run) != "done" or not path.is_file():
            continue
        df = pd.read_csv(path)
        df = df[df["policy"] == run.variant].assign(variant=run.variant, seed=run.seed)
        endings = [f"ended_{n}" for n in ENDINGS if f"ended_{n}" in df]
        frames.append(df[["variant", "seed", "town", "start", *[m for m in METRICS if m in df], *endings]])
    if not frames:
        return pd.DataFrame(columns=["variant", "seed", "town", "start", *METRICS])
    df = pd.concat(frames, ignore_index=True)
    order = {v: i for i, v in enumerate(grid.variants)}  # the grid's order: its first variant is the reference
    return df.sort_values(["variant", "seed"], key=lambda c: c.map(order) if c.name == "variant" else c,
                          kind="stable", ignore_index=True)


def training_cells(grid: GridConfig) -> set[tuple[str, int]]:
    """The (town, start) cells the grid's variants train on (``evaluation.train_cells``)."""
    return {(t, int(s)) for t, s in grid.evaluation.train_cells}


def cell_table(df: pd.DataFrame, grid: GridConfig, metric: str) -> pd.DataFrame:
    """Rows variant × town, columns Start k: ``mean [low, high]`` over seeds (``*`` = a training cell)."""
    train = training_cells(grid)
    rows = []
    for (variant, town), part in df.groupby(["variant", "town"], sort=False):
        row = {"variant": variant, "town": town}
        for start in grid.evaluation.starts:
            values = part[part["start"] == start][metric].to_numpy()
            mark = "*" if (town, start) in train else ""
            row[f"Start {start}"] = f"{bootstrap_mean(values)}{mark}" if len(values) else "–"
        row["seeds"] = int(part["seed"].nunique())
        rows.append(row)
    return pd.DataFrame(rows)


def seed_scores(df: pd.DataFrame, metric: str, towns: Sequence[str] | None = None) -> pd.Series:
    """Per (variant, seed): the metric averaged over its cells (of ``towns``)."""
    part = df if towns is None else df[df["town"].isin(list(towns))]
    return part.groupby(["variant", "seed"])[metric].mean()


def town_groups(df: pd.DataFrame, grid: GridConfig) -> dict[str, list[str]]:
    """Each town alone, then the towns no run trained on together (the generalisation claim)."""
    towns = list(dict.fromkeys(df["town"]))
    groups = {t: [t] for t in towns}
    trained = {t for t, _ in training_cells(grid)}
    unseen = [t for t in towns if t not in trained]
    if trained and len(unseen) > 1:
        groups[f"{', '.join(unseen)} (unseen)"] = unseen
    return groups


def comparison_table(df: pd.DataFrame, metric: str, groups: dict[str, list[str]] | None = None) -> pd.DataFrame:
    """Every variant against the first, per town: the mean paired difference over the seeds both
    ran (each seed's cells averaged) with its interval, and the probability of improvement."""
    variants = list(dict.fromkeys(df["variant"]))
    rows = []
    for town, towns in (groups or {t: [t] for t in dict.fromkeys(df["town"])}).items():
        scores = seed_scores(df, metric, towns)
        base = scores.get(variants[0])
        for v in variants[1:]:
            other = scores.get(v)
            if base is None or other is None:
                continue
            seeds = sorted(set(base.index) & set(other.index))
            if not seeds:
                continue
            diff = paired_difference(other.loc[seeds].to_numpy(), base.loc[seeds].to_numpy())
            real = _verdict(diff) if len(seeds) >= 3 else "too few seeds"
            rows.append({"town": town, "variant": v, "against": variants[0], "seeds": len(seeds),
                         "mean difference [95% CI]": str(diff),
                         "real": real,
                         "P(improvement)": round(probability_of_improvement(other.to_numpy(), base.to_numpy()), 3)})
    return pd.DataFrame(rows)


def _verdict(diff) -> str:
    """``yes`` when the interval excludes 0, ``negligible`` when it does by less than 0.01, else ``no``."""
    if diff.low > 0 or diff.high < 0:
        return "yes" if abs(diff.value) >= NEGLIGIBLE else "negligible"
    return "no"


def summary_table(df: pd.DataFrame, metric: str, groups: dict[str, list[str]] | None = None) -> pd.DataFrame:
    """Per variant × town over seeds: mean with interval, the interquartile mean, worst seed."""
    rows = []
    for town, towns in (groups or {t: [t] for t in dict.fromkeys(df["town"])}).items():
        scores = seed_scores(df, metric, towns)
        for variant in dict.fromkeys(df["variant"]):
            if variant not in scores.index.get_level_values(0):
                continue
            x = scores.loc[variant].to_numpy()
            rows.append({"variant": variant, "town": town, "seeds": len(x), "mean [95% CI]": str(bootstrap_mean(x)),
                         "IQM": round(interquartile_mean(x), 3), "worst seed": round(float(x.min()), 3)})
    return pd.DataFrame(rows)


def endings_table(df: pd.DataFrame, grid: GridConfig) -> pd.DataFrame:
    """Per variant, on its training cells and on the others: what ended the episodes, over the
    cells × seeds whose evaluation recorded it (runs evaluated before it was recorded are left out)."""
    columns = [f"ended_{n}" for n in ENDINGS]
    if not set(columns) <= set(df.columns):
        return pd.DataFrame()
    train = training_cells(grid)
    is_train = pd.Series([(t, int(s)) in train for t, s in zip(df["town"], df["start"])], index=df.index)
    rows = []
    for variant in dict.fromkeys(df["variant"]):
        for where, mask in (("training cells", is_train), ("other cells", ~is_train)):
            part = df[(df["variant"] == variant) & mask].dropna(subset=columns)
            if part.empty:
                continue
            rows.append({"variant": variant, "cells": where, "cells × seeds": len(part),
                         "seeds": int(part["seed"].nunique()),
                         "ended by": endings_text({n: float(part[f"ended_{n}"].mean()) for n in ENDINGS})})
    return pd.DataFrame(rows)


def route_table(df: pd.DataFrame, grid: GridConfig) -> pd.DataFrame:
    """Per evaluation cell: its route's junction commands (``drivesim-render routes``) beside each
    variant's route completion there (mean over seeds), so a failure can be read against the turn
    where it happened."""
    means = df.groupby(["variant", "town", "start"], sort=False)["route_completion"].mean()
    train = training_cells(grid)
    rows = []
    for r in route_rows(list(dict.fromkeys(df["town"]))):
        if r["start"] not in grid.evaluation.starts:
            continue
        mark = "*" if (r["town"], r["start"]) in train else ""
        row = {"town": r["town"], "start": f"{r['start']}{mark}",
               "junctions (command @ fraction of the route)": r["junctions"] or "–"}
        for variant in dict.fromkeys(df["variant"]):
            value = means.get((variant, r["town"], r["start"]))
            row[variant] = "–" if value is None else f"{value:.2f}"
        rows.append(row)
    return pd.DataFrame(rows)


def compute_table(grid: GridConfig) -> pd.DataFrame:
    """Per variant, over its finished runs: minutes of wall time per run (mean, min, max), the mean
    of each step (named by its program) and the machines they ran on."""
    rows = []
    for variant in grid.variants:
        runs = [r for r in plan(grid) if r.variant == variant and run_state(grid, r) == "done"]
        if not runs:
            continue
        per_step = [step_seconds(grid, r) for r in runs]
        totals = [sum(s) / 60 for s in per_step]
        names = [c[0].rpartition(".")[2] for c in step_commands(grid, runs[0])]
        steps = ", ".join(f"{name} {sum(s[i] for s in per_step) / len(runs) / 60:.1f}" for i, name in enumerate(names))
        machines = {str(m) for m in (ledger.entry(grid, r).get("machine") for r in runs) if m}
        rows.append({"variant": variant, "runs": len(runs), "minutes per run": f"{sum(totals) / len(totals):.1f}",
                     "min – max": f"{min(totals):.1f} – {max(totals):.1f}", "mean per step (minutes)": steps,
                     "machine": ", ".join(sorted(machines)) or "–"})
    return pd.DataFrame(rows)


def offline_table(grid: GridConfig) -> pd.DataFrame:
    """Rows variant × validation set (``val``: held-out episodes, ``town``: held-out towns), columns
    each error of the last row of the variants' ``metrics`` CSVs: ``mean [low, high]`` over seeds."""
    values: dict[tuple[str, str], dict[str, list[float]]] = {}
    for run in plan(grid):
        path = outputs(grid, run)["metrics"]
        if path is None or run_state(grid, run) != "done" or not path.is_file():
            continue
        last = pd.read_csv(path).iloc[-1]
        for column, value in last.items():
            split, _, name = str(column).partition("_mae_")
            if name and split in ("val", "town"):
                values.setdefault((run.variant, split), {}).setdefault(name, []).append(float(value))
    rows = [{"variant": v, "validation": split, "seeds": max(len(x) for x in cols.values()),
             **{name: str(bootstrap_mean(x)) for name, x in cols.items()}}
            for (v, split), cols in values.items()]
    return pd.DataFrame(rows)


def markdown(df: pd.DataFrame) -> str:
    """A frame as a Markdown table (cells as they print)."""
    head = "| " + " | ".join(map(str, df.columns)) + " |"
    rule = "|" + "---|" * len(df.columns)
    return "\n".join([head, rule, *("| " + " | ".join(map(str, row)) + " |" for row in df.itertuples(index=False))])


def write_report(grid: GridConfig, out_stem: Path, command: str) -> Path:
    """``<out_stem>.md`` (every table) and ``<out_stem>.csv`` (the per run × cell rows)."""
    df = collect(grid)
    out_stem.parent.mkdir(parents=True, exist_ok=True)
    df.to_csv(out_stem.with_suffix(".csv"), index=False)
    runs = plan(grid)
    states = [run_state(grid, r) for r in runs]
    lines = [f"# {grid.name}", "", f"Made by `{command}` at commit `{git_commit()}`.", "",
             f"{states.count('done')} of {len(runs)} runs done ({states.count('failed')} failed); "
             f"wall time of the finished steps {sum(run_seconds(grid, r) for r in runs) / 3600:.2f} h. "
             "Intervals: 95 % percentile bootstrap over training seeds; `*` marks a training cell.", ""]
    made = prepare_history(grid, prepare_commands(grid))
    if made:
        same = all(m["same_as_first"] for m in made)
        lines += [f"The `prepare` steps were made {len(made)} time(s) (a grid resumed on a fresh clone makes them "
                  "again); their models were " + ("bit-identical each time, so every run started from the same "
                  "data." if same else "**not** identical each time: runs of different sittings started from "
                  "different data (`prepare.json` in the ledger)."), ""]
    offline = offline_table(grid)
    if not offline.empty:
        lines += ["## Offline errors (mean absolute, last epoch)", "",
                  "`val`: held-out episodes of the training towns; `town`: towns no model trained on.", "",
                  markdown(offline), ""]
    for metric, title in METRICS.items():
        if metric not in df or df.empty:
            continue
        lines += [f"## {title[:1].upper() + title[1:]}", "", markdown(cell_table(df, grid, metric)), "",
                  "Per variant and town, each seed's cells averaged:", "",
                  markdown(summary_table(df, metric, town_groups(df, grid))), ""]
        comparison = comparison_table(df, metric, town_groups(df, grid))
        if not comparison.empty:
            lines += ["Against the first variant, paired by seed:", "", markdown(comparison), ""]
    if not df.empty and "route_completion" in df:
        lines += ["## Where the routes turn", "",
                  "Each cell's route: the command at each junction it crosses and where, as a fraction of the "
                  "route (`drivesim-render routes`), beside each variant's route completion there.", "",
                  markdown(route_table(df, grid)), ""]
    endings = endings_table(df, grid)
    if not endings.empty:
        lines += ["## How the episodes ended", "",
                  "The first that held at an episode's last step: the route's end (success), a collision, off the "
                  "road, off the route (more than 8 m from it: a wrong turn), the lead lost, blocked, else the "
                  "step limit (timeout). Only runs evaluated since this was recorded count.", "",
                  markdown(endings), ""]
    compute = compute_table(grid)
    if not compute.empty:
        lines += ["## Compute", "",
                  "Wall time of the finished runs' steps (each beside whatever else the machine ran):", "",
                  markdown(compute), ""]
        if made and made[-1].get("seconds"):
            lines += [f"The `prepare` steps took {sum(made[-1]['seconds']) / 60:.1f} minutes when last made "
                      f"({made[-1].get('machine', '?')}).", ""]
    curves = write_curves(grid, out_stem)
    if curves is not None:
        lines += ["## Learning curves", "", f"![learning curves]({curves.name})", ""]
    path = out_stem.with_suffix(".md")
    path.write_text("\n".join(lines))
    return path
