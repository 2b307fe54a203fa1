"""A grid's learning curves: per variant, a training metric against env steps, the mean over
training seeds with its band (a 95 % bootstrap from ``MIN_SEEDS`` seeds, else the seeds' range;
each seed's log smoothed and put on one step axis)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from drivesim.experiments.config import GridConfig
from drivesim.experiments.runner import outputs, plan, run_state
from drivesim.experiments.stats import MIN_SEEDS, band

CURVE_METRICS = {"route_completion": "route completion (training episodes)", "return_mean": "episode return"}
POINTS = 40  # the common step axis
SMOOTHING = 5  # logged rows in the rolling mean (one row holds few finished episodes)
RESAMPLES = 2_000  # per point of the band; the table's intervals use more


def _seed_curve(path: Path, metric: str) -> tuple[np.ndarray, np.ndarray] | None:
    df = pd.read_csv(path)
    if metric not in df or "env_steps" not in df:
        return None
    part = df[["env_steps", metric]].apply(pd.to_numeric, errors="coerce").dropna()
    if len(part) < 2:
        return None
    return part["env_steps"].to_numpy(float), part[metric].rolling(SMOOTHING, min_periods=1).mean().to_numpy(float)


def curve_table(grid: GridConfig, metric: str) -> pd.DataFrame:
    """Rows variant × env step: ``mean``, ``low``, ``high`` over the seeds whose logs reach that
    step (the axis ends at the shortest seed's last step, so every point has every seed)."""
    per_variant: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    for run in plan(grid):
        path = outputs(grid, run)["curve"]
        if path is None or run_state(grid, run) != "done" or not path.is_file():
            continue
        curve = _seed_curve(path, metric)
        if curve is not None:
            per_variant.setdefault(run.variant, []).append(curve)
    rows = []
    for variant, curves in per_variant.items():
        end = min(steps[-1] for steps, _ in curves)
        start = max(steps[0] for steps, _ in curves)
        for step in np.linspace(start, end, POINTS):
            values = [np.interp(step, steps, y) for steps, y in curves]
            mean, low, high = band(values, resamples=RESAMPLES)
            rows.append({"variant": variant, "env_steps": round(float(step)), "mean": mean,
                         "low": low, "high": high, "seeds": len(values)})
    return pd.DataFrame(rows)


def write_curves(grid: GridConfig, out_stem: Path) -> Path | None:
    """``<out_stem>_curves.png`` (one panel per metric) and ``_curves.csv``; None without logs."""
    tables = {m: curve_table(grid, m) for m in CURVE_METRICS}
    tables = {m: t for m, t in tables.items() if not t.empty}
    if not tables:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(tables), figsize=(6.5 * len(tables), 3.8), squeeze=False)
    for ax, (metric, table) in zip(axes[0], tables.items()):
        for variant, part in table.groupby("variant", sort=False):
            n = int(part["seeds"].iloc[0])
            line, = ax.plot(part["env_steps"], part["mean"], label=f"{variant} ({n} seed{'s' if n != 1 else ''})")
            ax.fill_between(part["env_steps"], part["low"], part["high"], color=line.get_color(), alpha=0.2)
        ax.set_xlabel("env steps")
        ax.set_ylabel(CURVE_METRICS[metric])
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"{grid.name}: mean over training seeds; band: 95 % bootstrap from {MIN_SEEDS} seeds, "
                 "else the seeds' range")
    fig.tight_layout()
    png = Path(f"{out_stem}_curves.png")
    fig.savefig(png, dpi=110)
    plt.close(fig)
    pd.concat([t.assign(metric=m) for m, t in tables.items()], ignore_index=True).to_csv(
        Path(f"{out_stem}_curves.csv"), index=False)
    return png
