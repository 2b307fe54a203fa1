"""A grid's sweep: each model's score along the grid's ``sweep_axis`` (a generalisation curve:
held-out score against the number of training towns), as a table and a figure. Each point is a
variant (``sweep: [model, value]``); its score per training seed is the mean over the cells, and
the spread is the seeds' range below :data:`MIN_SEEDS` seeds (a percentile bootstrap over so few
is only that), a 95 % stratified bootstrap from there on."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from drivesim.experiments.config import GridConfig
from drivesim.experiments.stats import MIN_SEEDS, compare, summarise

SWEEP_METRICS = {"driving_score": "driving score", "route_completion": "route completion"}


def sweep_points(grid: GridConfig) -> dict[str, tuple[str, float]]:
    """Variant → (model, value), in the grid's order."""
    return {name: (v.sweep[0], float(v.sweep[1])) for name, v in grid.variants.items() if v.sweep}


def _matrix(df: pd.DataFrame, variant: str, metric: str) -> pd.DataFrame:
    part = df[df["variant"] == variant]
    return part.pivot_table(index="seed", columns=["town", "start"], values=metric, aggfunc="mean").dropna()


def _value_text(value: float) -> str:
    return f"{value:g}"


def sweep_table(df: pd.DataFrame, grid: GridConfig, metric: str) -> pd.DataFrame:
    """Rows: the axis values; per model its score (mean over seeds, with the seeds' range or the
    interval) and the change from the previous value; then each later model's paired difference
    from the first (by training seed and cell) in words."""
    points = sweep_points(grid)
    models = list(dict.fromkeys(m for m, _ in points.values()))
    at = {(m, v): name for name, (m, v) in points.items()}
    rows = []
    previous: dict[str, float] = {}
    for value in sorted({v for _, v in points.values()}):
        row: dict[str, str] = {grid.sweep_axis: _value_text(value)}
        for model in models:
            variant = at.get((model, value))
            m = _matrix(df, variant, metric) if variant else pd.DataFrame()
            if m.empty:
                row[model] = row[f"{model} change"] = "–"
                continue
            s = summarise(m.to_numpy(float))
            row[model] = s.text()
            row[f"{model} change"] = f"{s.mean - previous[model]:+.3f}" if model in previous else "–"
            previous[model] = s.mean
        for model in models[1:]:
            row[f"{models[0]} − {model}"] = _paired_words(df, at.get((models[0], value)), at.get((model, value)), metric)
        rows.append(row)
    return pd.DataFrame(rows)


def _paired_words(df: pd.DataFrame, first: str | None, other: str | None, metric: str) -> str:
    if first is None or other is None:
        return "–"
    a, b = _matrix(df, first, metric), _matrix(df, other, metric)
    seeds = a.index.intersection(b.index)
    cells = a.columns.intersection(b.columns)
    if len(seeds) == 0 or len(cells) == 0:
        return "–"
    episodes = int(df["episodes"].min()) if "episodes" in df and df["episodes"].notna().any() else 1
    c = compare(a.loc[seeds, cells].to_numpy(float), b.loc[seeds, cells].to_numpy(float), episodes)
    return f"{c.difference:+.3f}, {c.seeds_words()} ({c.verdict()})"


def reference_text(df: pd.DataFrame, grid: GridConfig, metric: str) -> str:
    """The variants outside the sweep (the expert, random) as one line of means."""
    swept = sweep_points(grid)
    parts = [f"{v} {df[df['variant'] == v][metric].mean():.3f}" for v in grid.variants
             if v not in swept and (df["variant"] == v).any() and metric in df]
    return "References (not swept): " + ", ".join(parts) + "." if parts else ""


def write_sweep_figure(df: pd.DataFrame, grid: GridConfig, out_stem: Path) -> Path | None:
    """``<out_stem>_sweep.png``: one panel per metric, each model's mean over seeds along the
    axis (log scale) with its spread, the reference variants as dashed lines; None without data."""
    points = sweep_points(grid)
    metrics = [m for m in SWEEP_METRICS if m in df and df[m].notna().any()]
    if not points or not metrics or not df["variant"].isin(list(points)).any():
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(metrics), figsize=(5.5 * len(metrics), 3.8), squeeze=False)
    models = list(dict.fromkeys(m for m, _ in points.values()))
    for ax, metric in zip(axes[0], metrics):
        for model in models:
            xs, means, lows, highs, seeds = [], [], [], [], []
            for variant, (m, value) in sorted(points.items(), key=lambda kv: kv[1][1]):
                matrix = _matrix(df, variant, metric) if m == model else pd.DataFrame()
                if matrix.empty:
                    continue
                s = summarise(matrix.to_numpy(float))
                lo, hi = s.stratified or (min(s.seed_means), max(s.seed_means))
                xs.append(value), means.append(s.mean), lows.append(lo), highs.append(hi), seeds.append(s.n_seeds)
            if xs:
                err = np.array([np.subtract(means, lows), np.subtract(highs, means)])
                ax.errorbar(xs, means, yerr=err, marker="o", capsize=3,
                            label=f"{model} ({min(seeds)}–{max(seeds)} seeds)" if min(seeds) != max(seeds)
                            else f"{model} ({seeds[0]} seeds)")
        for variant in (v for v in grid.variants if v not in points and (df["variant"] == v).any()):
            ax.axhline(df[df["variant"] == variant][metric].mean(), ls="--", lw=1, color="grey")
            ax.annotate(variant, (1.0, df[df["variant"] == variant][metric].mean()), xycoords=("axes fraction", "data"),
                        ha="right", va="bottom", fontsize=8, color="grey")
        ax.set_xscale("log", base=2)
        values = sorted({v for _, v in points.values()})
        ax.set_xticks(values, [_value_text(v) for v in values])
        ax.minorticks_off()
        ax.set_xlabel(grid.sweep_axis)
        ax.set_ylabel(SWEEP_METRICS[metric])
        ax.set_ylim(0, 1.05)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper left")
    fig.suptitle(f"{grid.name}: mean over training seeds; bars: the seeds' range below {MIN_SEEDS} seeds, "
                 "else a 95 % bootstrap", fontsize=9)
    fig.tight_layout()
    png = Path(f"{out_stem}_sweep.png")
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return png


def sweep_lines(df: pd.DataFrame, grid: GridConfig, out_stem: Path) -> list[str]:
    """The report's sweep section (nothing for a grid without one)."""
    if not sweep_points(grid) or df.empty:
        return []
    lines = [f"## Along the sweep: {grid.sweep_axis}", "",
             "Each model's score per point: the mean over training seeds of each seed's mean over the cells, with "
             f"the seeds' range below {MIN_SEEDS} seeds, else the 95 % stratified interval; `change` is the step "
             "from the previous point; the paired difference is by training seed and cell.", ""]
    from drivesim.experiments.report import markdown

    for metric, title in SWEEP_METRICS.items():
        if metric not in df or not df[metric].notna().any():
            continue
        lines += [f"**{title[:1].upper() + title[1:]}**", "", markdown(sweep_table(df, grid, metric)), ""]
        reference = reference_text(df, grid, metric)
        lines += [reference, ""] if reference else []
    png = write_sweep_figure(df, grid, out_stem)
    if png is not None:
        lines += [f"![{grid.sweep_axis}]({png.name})", ""]
    return lines
