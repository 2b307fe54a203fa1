"""A grid's tables: per cell and variant the mean over training seeds, in the paper's layout (rows
variant × town, columns Start 1–4, training cells marked), per town group the stratified and
crossed bootstraps over seeds × cells, the paired comparison of every variant with the first one
on the same seeds and cells (:mod:`experiments.stats`), what ended the episodes, and the code and
data every run came from."""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd

from drivesim.evaluation.rollout import ENDINGS
from drivesim.evaluation.tables import STEP_SHARES, endings_text
from drivesim.experiments.config import GridConfig
from drivesim.experiments.curves import write_curves
from drivesim.experiments import ledger
from drivesim.experiments.ledger import git_commit, prepare_history
from drivesim.experiments.runner import (outputs, plan, prepare_commands, run_seconds, run_state, step_commands,
                                step_seconds)
from drivesim.experiments.report_sweep import sweep_lines
from drivesim.experiments.report_headline import headline_lines, missing_endings
from drivesim.experiments.report_provenance import prepare_lines, provenance_lines
from drivesim.experiments.stats import (MIN_SEEDS, MIN_TRAFFIC_SEEDS, NEGLIGIBLE, PERMUTATION_LEVEL, compare, fmt_p,
                               min_permutation_p, summarise)
from scenes.route_summary import route_rows

#: the metrics a report tabulates, where the runs' evaluations have them; Follow's
#: ``collision_free`` is left out where ``followed_safely`` exists (losing the lead is not safe)
METRICS = {"route_completion": "route completion", "driving_score": "driving score",
           "collision_free": "collision-free rate",
           "followed_safely": "followed safely (Follow: the lead kept to the end, no collision)",
           # Follow's: the share of the steps in the safe gap (1-3 s moving, 2-15 m stopped), weighted by steps
           "safe_band_fraction": "steps in the safe gap (Follow)",
           "max_return": "maximum episode reward"}
CELL_COUNTS = ("episodes", "steps")


def collect(grid: GridConfig) -> pd.DataFrame:
    """One row per finished run × cell: variant, seed, town, start, its episodes and steps, the
    metrics and, where the run's evaluation recorded them, the shares of its episodes each ending
    ended (``ended_<name>``)."""
    frames = []
    for run in plan(grid):
        path = outputs(grid, run)["eval"]
        if run_state(grid, run) != "done" or not path.is_file():
            continue
        df = pd.read_csv(path)
        df = df[df["policy"] == run.variant].assign(variant=run.variant, seed=run.seed)
        endings = [f"ended_{n}" for n in ENDINGS if f"ended_{n}" in df]
        keep = [c for c in (*CELL_COUNTS, *METRICS) if c in df]
        frames.append(df[["variant", "seed", "town", "start", *keep, *endings]])
    if not frames:
        return pd.DataFrame(columns=["variant", "seed", "town", "start", *METRICS])
    df = pd.concat(frames, ignore_index=True)
    order = {v: i for i, v in enumerate(grid.variants)}  # the grid's order: its first variant is the reference
    return df.sort_values(["variant", "seed"], key=lambda c: c.map(order) if c.name == "variant" else c,
                          kind="stable", ignore_index=True)


def report_metrics(df: pd.DataFrame) -> dict[str, str]:
    """The :data:`METRICS` the rows have (Follow's collision-free rate left out beside followed-safely)."""
    present = {m: t for m, t in METRICS.items() if m in df and df[m].notna().any()}
    if "followed_safely" in present:
        present.pop("collision_free", None)
    return present


def training_cells(grid: GridConfig) -> set[tuple[str, int]]:
    """The (town, start) cells the grid's variants train on (``evaluation.train_cells``); starts as
    strings, since a suite's cells are routes named by their ids."""
    return {(t, str(s)) for t, s in grid.evaluation.train_cells}


def traffic_seeds(df: pd.DataFrame) -> int:
    """The fewest episodes (traffic seeds) any cell of the rows had (1 where not recorded)."""
    if "episodes" not in df or df["episodes"].isna().all():
        return 1
    return int(df["episodes"].min())


def score_matrix(df: pd.DataFrame, variant: str, metric: str, towns: Sequence[str] | None = None,
                 seeds: Sequence[int] | None = None, cells: Sequence[tuple] | None = None
                 ) -> tuple[np.ndarray, np.ndarray | None, list[int], list[tuple]]:
    """``variant``'s seeds × cells matrix of ``metric`` (the cells of ``towns``; only ``seeds`` and
    ``cells`` when given), its step weights for a share of steps (else None), the seeds and the cells."""
    part = df[df["variant"] == variant]
    if towns is not None:
        part = part[part["town"].isin(list(towns))]
    table = part.pivot_table(index="seed", columns=["town", "start"], values=metric, aggfunc="mean")
    weights = None
    if metric in STEP_SHARES and "steps" in part and part["steps"].notna().all():
        weights = part.pivot_table(index="seed", columns=["town", "start"], values="steps", aggfunc="sum")
    table = table.loc[list(seeds) if seeds is not None else table.index,
                      list(cells) if cells is not None else table.columns].dropna(axis=0, how="any")
    w = None if weights is None else weights.loc[table.index, table.columns].to_numpy(float)
    return table.to_numpy(float), w, [int(s) for s in table.index], list(table.columns)


def cell_table(df: pd.DataFrame, grid: GridConfig, metric: str) -> pd.DataFrame:
    """Rows variant × town, columns Start k: the mean over seeds, with its 95 % interval from
    :data:`MIN_SEEDS` seeds, else the seeds' range (``*`` = a training cell)."""
    train = training_cells(grid)
    rows = []
    if grid.evaluation.suite:
        return route_cells(df, metric)
    for (variant, town), part in df.groupby(["variant", "town"], sort=False):
        row = {"variant": variant, "town": town}
        for start in grid.evaluation.starts:
            values = part[part["start"] == start][metric].dropna().to_numpy()
            mark = "*" if (town, str(start)) in train else ""
            row[f"Start {start}"] = f"{summarise(values).text()}{mark}" if len(values) else "–"
        row["seeds"] = int(part["seed"].nunique())
        rows.append(row)
    return pd.DataFrame(rows)


def route_cells(df: pd.DataFrame, metric: str) -> pd.DataFrame:
    """A suite grid's cell table: rows variant × route (its town and id), the mean over seeds."""
    rows = [{"variant": variant, "town": town, "route": route,
             "over seeds": summarise(part[metric].dropna().to_numpy()).text(), "seeds": int(part["seed"].nunique())}
            for (variant, town, route), part in df.groupby(["variant", "town", "start"], sort=False)]
    return pd.DataFrame(rows)


def town_groups(df: pd.DataFrame, grid: GridConfig) -> dict[str, list[str]]:
    """Each town alone, then the towns no run trained on together (the generalisation claim); a
    suite's routes all together (they are held out)."""
    towns = list(dict.fromkeys(df["town"]))
    if grid.evaluation.suite:
        return {f"suite {grid.evaluation.suite}: every route": towns}
    groups = {t: [t] for t in towns}
    trained = {t for t, _ in training_cells(grid)}
    unseen = [t for t in towns if t not in trained]
    if trained and len(unseen) > 1:
        groups[f"{', '.join(unseen)} (unseen)"] = unseen
    return groups


def summary_table(df: pd.DataFrame, metric: str, groups: dict[str, list[str]]) -> pd.DataFrame:
    """Per variant × town group over seeds × cells: the mean (its stratified interval from
    :data:`MIN_SEEDS` seeds, else the seeds' range), the crossed interval, the IQM, the worst seed."""
    rows = []
    for town, towns in groups.items():
        for variant in dict.fromkeys(df["variant"]):
            x, w, seeds, cells = score_matrix(df, variant, metric, towns)
            if not seeds:
                continue
            s = summarise(x, w)
            crossed = "–" if s.crossed is None else f"[{s.crossed[0]:.3f}, {s.crossed[1]:.3f}]"
            rows.append({"variant": variant, "town": town, "seeds": len(seeds), "cells": len(cells),
                         "traffic seeds / cell": traffic_seeds(df[(df["variant"] == variant) & df["town"].isin(towns)]),
                         "mean [stratified 95 %]": s.text(), "crossed 95 %": crossed, "IQM": round(s.iqm, 3),
                         "worst seed": round(min(s.seed_means), 3)})
    return pd.DataFrame(rows)


def comparison_table(df: pd.DataFrame, metric: str, groups: dict[str, list[str]]) -> pd.DataFrame:
    """Every variant against the first, per town group, paired by seed and cell: the mean
    difference, how many seeds agree, both intervals, the tests and the verdict."""
    variants = list(dict.fromkeys(df["variant"]))
    rows = []
    for town, towns in groups.items():
        base, _, base_seeds, base_cells = score_matrix(df, variants[0], metric, towns)
        for v in variants[1:]:
            _, _, seeds, cells = score_matrix(df, v, metric, towns)
            seeds = [s for s in seeds if s in base_seeds]
            cells = [c for c in cells if c in base_cells]
            if not seeds or not cells:
                continue
            x, wx, _, _ = score_matrix(df, v, metric, towns, seeds, cells)
            y, wy, _, _ = score_matrix(df, variants[0], metric, towns, seeds, cells)
            part = df[df["variant"].isin([v, variants[0]]) & df["town"].isin(towns) & df["seed"].isin(seeds)]
            c = compare(x, y, traffic_seeds(part), wx, wy)
            rows.append({"town": town, "variant": v, "against": variants[0], "seeds": c.n_seeds,
                         "difference": f"{c.difference:+.3f}", "by seed": c.seeds_words(),
                         "95 % stratified / crossed": c.interval_text(),
                         "p (seeds: permutation, sign)": f"{fmt_p(c.permutation_p)}, {fmt_p(c.sign_p)}",
                         "seed × cell pairs higher / lower (sign p)":
                             f"{c.pairs_higher} / {c.pairs_lower} ({fmt_p(c.pairs_sign_p)})",
                         "verdict": c.verdict()})
    return pd.DataFrame(rows)


def sample_sizes(df: pd.DataFrame) -> str:
    """A sentence naming each variant's training seeds and the traffic seeds per cell, against the
    floor below which no difference is tested."""
    seeds = ", ".join(f"{v} {df[df['variant'] == v]['seed'].nunique()}" for v in dict.fromkeys(df["variant"]))
    return (f"Sample sizes: training seeds {seeds}; traffic seeds per cell {traffic_seeds(df)}. A difference is "
            f"tested only with at least {MIN_SEEDS} training seeds and {MIN_TRAFFIC_SEEDS} traffic seeds per cell, "
            f"and called significant only when both its stratified and its crossed 95 % intervals exclude 0 by "
            f"{NEGLIGIBLE} or more and the exact permutation p over seeds is under {PERMUTATION_LEVEL} (at "
            f"{MIN_SEEDS} seeds: every seed agrees); below {MIN_SEEDS} seeds a value shows the seeds' range and a "
            f"difference the number of seeds that agree (\"k of n seeds\"), never an interval. With n seeds the exact two-sided "
            f"permutation p cannot fall below 2/2^n ({min_permutation_p(MIN_SEEDS):.4f} at {MIN_SEEDS}).")


def endings_table(df: pd.DataFrame, grid: GridConfig) -> pd.DataFrame:
    """Per variant, on its training cells and on the others: what ended the episodes, over the
    cells × seeds whose evaluation recorded it (:func:`missing_endings` names the others)."""
    columns = [f"ended_{n}" for n in ENDINGS]
    if not set(columns) <= set(df.columns):
        return pd.DataFrame()
    train = training_cells(grid)
    is_train = pd.Series([(t, str(s)) in train for t, s in zip(df["town"], df["start"])], index=df.index)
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
        mark = "*" if (r["town"], str(r["start"])) in train else ""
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
    each error of the last row of the variants' ``metrics`` CSVs over seeds (:meth:`Summary.text`)."""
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
             **{name: summarise(x).text() for name, x in cols.items()}}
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
             "`*` marks a training cell.", ""]
    if not df.empty:
        lines += [sample_sizes(df), ""]
    lines += headline_lines(df, grid) + sweep_lines(df, grid, out_stem) + provenance_lines(grid)
    made = prepare_history(grid, prepare_commands(grid))
    lines += prepare_lines(made)
    offline = offline_table(grid)
    if not offline.empty:
        lines += ["## Offline errors (mean absolute, last epoch)", "",
                  "`val`: held-out episodes of the training towns; `town`: towns no model trained on.", "",
                  markdown(offline), ""]
    for metric, title in ({} if df.empty else report_metrics(df)).items():
        lines += [f"## {title[:1].upper() + title[1:]}", "", markdown(cell_table(df, grid, metric)), "",
                  "Per variant and town over seeds × cells (stratified: seeds resampled within each cell; "
                  "crossed: seeds and cells resampled; each at 95 %" + (", weighted by steps" if metric in STEP_SHARES
                                                                         else "") + "):", "",
                  markdown(summary_table(df, metric, town_groups(df, grid))), ""]
        comparison = comparison_table(df, metric, town_groups(df, grid))
        if not comparison.empty:
            lines += ["Against the first variant, paired by training seed and cell (p: exact two-sided tests over "
                      "the seeds' mean differences; the seed × cell pairs' sign test treats pairs as independent, "
                      "which they are not, and is for reading only):", "", markdown(comparison), ""]
    if not df.empty and "route_completion" in df and not grid.evaluation.suite:
        lines += ["## Where the routes turn", "",
                  "Each cell's route: the command at each junction it crosses and where, as a fraction of the "
                  "route (`drivesim-render routes`), beside each variant's route completion there.", "",
                  markdown(route_table(df, grid)), ""]
    endings = endings_table(df, grid)
    if not endings.empty:
        lines += ["## How the episodes ended", "",
                  "The first that held at an episode's last step: the route's end (success), a collision, off the "
                  "road, off the route (more than 8 m from it: a wrong turn), the lead lost, blocked, else the "
                  "step limit (timeout).", "", markdown(endings), ""]
    lacking = missing_endings(df)
    if lacking:
        lines += [f"**{len(lacking)} run(s) recorded no endings** (evaluated before endings were recorded; left out "
                  f"above): {', '.join(lacking)}.", ""]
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
