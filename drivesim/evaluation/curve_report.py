"""The held-out curve's tables and figure from its points' cell tables (``drivesim-eval curve``).

A point is one checkpoint's ``step_<env steps>.csv`` (a row per town × start). Across runs the
summary counts finished runs only, at the env steps every one of them has a point for, and says
"k of n runs" rather than an interval: with a handful of training seeds a percentile interval is
only their range.
"""
from __future__ import annotations

import re
from pathlib import Path
from typing import Mapping

import pandas as pd

METRICS = ("route_completion", "driving_score", "collision_free", "success")
_STEP = re.compile(r"^step_(\d+)\.csv$")


def _episode_means(path: Path) -> dict[str, float | int]:
    """``episodes`` and the episode means of :data:`METRICS` of one cell table."""
    cells = pd.read_csv(path)
    n = cells["episodes"].sum()
    return {"episodes": int(n), **{k: float((cells[k] * cells["episodes"]).sum() / max(n, 1)) for k in METRICS}}


def run_points(folder: Path) -> pd.DataFrame:
    """One row per point of a run: ``env_steps``, ``episodes`` and the episode means of :data:`METRICS`."""
    rows = []
    for path in sorted(Path(folder).glob("step_*.csv")):
        m = _STEP.match(path.name)
        if m:
            rows.append({"env_steps": int(m.group(1)), **_episode_means(path)})
    return pd.DataFrame(rows, columns=["env_steps", "episodes", *METRICS])


def baseline_rows(out: Path) -> pd.DataFrame:
    """One row per baseline driven on the curve's grid (``<out>/baselines/<name>.csv``)."""
    rows = [{"baseline": path.stem, **_episode_means(path)}
            for path in sorted((Path(out) / "baselines").glob("*.csv"))]
    return pd.DataFrame(rows, columns=["baseline", "episodes", *METRICS])


def curve_frame(out: Path, finished: Mapping[str, bool]) -> pd.DataFrame:
    """Every run's points: columns ``run``, ``finished`` and :func:`run_points`'."""
    parts = [run_points(out / label).assign(run=label, finished=done) for label, done in finished.items()]
    parts = [p for p in parts if not p.empty]
    if not parts:
        return pd.DataFrame(columns=["run", "finished", "env_steps", "episodes", *METRICS])
    frame = pd.concat(parts, ignore_index=True)
    return frame[["run", "finished", "env_steps", "episodes", *METRICS]]


def across_runs(frame: pd.DataFrame, metric: str, target: float) -> pd.DataFrame:
    """Per env step that every finished run has: the mean, lowest and highest of ``metric`` and
    how many runs reach ``target``."""
    done = frame[frame["finished"]]
    runs = done["run"].nunique()
    if runs == 0:
        return pd.DataFrame(columns=["env_steps", "runs", "mean", "lowest", "highest", "reach"])
    g = done.groupby("env_steps")[metric]
    table = pd.DataFrame({"runs": g.size(), "mean": g.mean(), "lowest": g.min(), "highest": g.max(),
                          "reach": g.apply(lambda v: int((v >= target).sum()))}).reset_index()
    return table[table["runs"] == runs].reset_index(drop=True)


def first_reach(frame: pd.DataFrame, metric: str, target: float) -> dict[str, int | None]:
    """Each run's first env steps with ``metric`` at or above ``target`` (None: never)."""
    out: dict[str, int | None] = {}
    for run, part in frame.groupby("run", sort=False):
        hit = part[part[metric] >= target].sort_values("env_steps")
        out[str(run)] = int(hit["env_steps"].iloc[0]) if len(hit) else None
    return out


def _pct(x: float) -> str:
    return f"{x:.1%}"


def markdown(frame: pd.DataFrame, grid_text: str, target: float, budgets: Mapping[str, str],
             baselines: pd.DataFrame | None = None) -> str:
    """The baselines on the same grid; per run its points; then the finished runs together;
    unfinished runs named as such."""
    lines = [f"# Held-out learning curve\n\n{grid_text}\n"]
    if baselines is not None and not baselines.empty:
        lines += ["## Baselines on the same grid\n",
                  "The same towns, starts, traffic seeds and step cap: what the expert completes here is the most",
                  "a run's points can reach.\n",
                  "| baseline | episodes | route completion | driving score | collision-free | success |",
                  "|---|---:|---:|---:|---:|---:|",
                  *(f"| {r.baseline} | {r.episodes} | {_pct(r.route_completion)} | {r.driving_score:.3f} | "
                    f"{_pct(r.collision_free)} | {_pct(r.success)} |" for _, r in baselines.iterrows())]
        expert = baselines[baselines["baseline"] == "expert"]
        if not expert.empty and float(expert["route_completion"].iloc[0]) < target:
            lines += ["", f"**The expert completes {_pct(float(expert['route_completion'].iloc[0]))} here, below the "
                      f"{target:.0%} target**: the grid (its step cap, most likely) bounds every run below it."]
        lines.append("")
    lines += ["## Each run's points\n",
             "| run | env steps | episodes | route completion | driving score | collision-free | success |",
             "|---|---:|---:|---:|---:|---:|---:|"]
    for _, r in frame.sort_values(["run", "env_steps"], kind="stable").iterrows():
        lines.append(f"| {r.run} | {r.env_steps:,} | {r.episodes} | {_pct(r.route_completion)} | "
                     f"{r.driving_score:.3f} | {_pct(r.collision_free)} | {_pct(r.success)} |")
    unfinished = [run for run, done in frame.groupby("run", sort=False)["finished"].first().items() if not done]
    if unfinished:
        lines += ["", "Unfinished, not a result (drawn dashed, left out below): " +
                  ", ".join(f"{run} ({budgets.get(run, '?')})" for run in unfinished) + "."]
    summary = across_runs(frame, "route_completion", target)
    lines += ["", f"## Finished runs together (route completion; reach = runs at or above {target:.0%})\n"]
    if summary.empty:
        lines.append("No env step is shared by every finished run (or no run has finished).")
    else:
        lines += ["| env steps | runs | mean | lowest | highest | reach |", "|---:|---:|---:|---:|---:|---:|"]
        for _, r in summary.iterrows():
            lines.append(f"| {int(r.env_steps):,} | {int(r.runs)} | {_pct(r['mean'])} | {_pct(r.lowest)} | "
                         f"{_pct(r.highest)} | {int(r.reach)} of {int(r.runs)} |")
    reach = first_reach(frame[frame["finished"]], "route_completion", target)
    if reach:
        lines += ["", f"First env steps at or above {target:.0%} route completion: " +
                  ", ".join(f"{run} {'never' if s is None else f'{s:,}'}" for run, s in reach.items()) + "."]
    return "\n".join(lines) + "\n"


def plot(frame: pd.DataFrame, path: Path, target: float, title: str, baselines: pd.DataFrame | None = None) -> Path:
    """Route completion and driving score against env steps: a line per run (dashed: unfinished),
    the finished runs' mean in black, each baseline a horizontal line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for ax, metric in zip(axes, ("route_completion", "driving_score")):
        for run, part in frame.groupby("run", sort=False):
            part = part.sort_values("env_steps")
            ax.plot(part["env_steps"], part[metric], marker="o", ms=3, alpha=0.7,
                    ls="-" if part["finished"].iloc[0] else "--",
                    label=str(run) if part["finished"].iloc[0] else f"{run} (unfinished)")
        summary = across_runs(frame, metric, target)
        if not summary.empty:
            ax.plot(summary["env_steps"], summary["mean"], color="black", lw=2, label="mean (finished)")
        for _, b in (baselines if baselines is not None else pd.DataFrame()).iterrows():
            ax.axhline(b[metric], color="tab:green" if b.baseline == "expert" else "tab:red", lw=1.0, ls="-.",
                       label=f"{b.baseline} (same grid)")
        if metric == "route_completion":
            ax.axhline(target, color="grey", lw=0.8, ls=":")
        ax.set_xlabel("env steps")
        ax.set_ylabel(metric.replace("_", " "))
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_curve(out: Path, finished: Mapping[str, bool], grid_text: str, target: float,
                budgets: Mapping[str, str]) -> tuple[Path, Path, Path | None]:
    """``curve.csv`` (every run), ``<run>/curve.csv`` (each run's, the shape a grid's ``curve:``
    reads), ``curve.md`` and ``curve.png`` (None without points), with the baselines driven
    into ``<out>/baselines/``."""
    frame = curve_frame(out, finished)
    frame.to_csv(out / "curve.csv", index=False)
    for label in finished:
        part = frame[frame["run"] == label].sort_values("env_steps")
        if (out / label).is_dir():
            part.to_csv(out / label / "curve.csv", index=False)
    baselines = baseline_rows(out)
    md = out / "curve.md"
    md.write_text(markdown(frame, grid_text, target, budgets, baselines))
    png = plot(frame, out / "curve.png", target, grid_text, baselines) if not frame.empty else None
    return out / "curve.csv", md, png
