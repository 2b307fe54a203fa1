"""Results over training seeds: the per-seed table and the mean and spread across seeds.

Input is the per-cell CSV ``drivesim-eval --out`` writes (one row per policy × town × start),
one file per training seed (or one file holding several seeds as separately labelled
policies). A *run* is one (file, policy label) pair: one trained policy. Per run and town the
route completion is the mean over the starts, collision-free the episode-weighted fraction;
across runs of one group (runs sharing a group label) the table gives mean, sample standard
deviation and the worst run, so "3 of 3 seeds reach the target" can be read off directly.
Follow's shares of steps in, under and over the safe gap are carried along when the cells have
them: per run the mean of its episodes' shares (a cell holds no step counts; ``drivesim-eval``'s
summary instead pools all steps, which weights long episodes more), then mean ± std and the
range across runs.
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import pandas as pd

from drivesim.envs.follow import EPISODE_SHARES

REQUIRED = ("policy", "town", "start", "episodes", "route_completion", "collision_free", "driving_score")
SHARE_TITLES = {"safe_band_fraction": "in the gap (episode mean)", "too_close_fraction": "too close",
                "too_far_fraction": "too far"}


def _shares(df: pd.DataFrame) -> list[str]:
    """The Follow share columns ``df`` has values for."""
    return [k for k in EPISODE_SHARES if k in df.columns and df[k].notna().any()]


def read_runs(files: Sequence[str | Path], group: str | None = None, policies: Sequence[str] | None = None
              ) -> pd.DataFrame:
    """The cells of every run in ``files``: columns ``group``, ``run`` (``file:policy``) and the CSV's.
    ``group`` names all runs (e.g. ``"SAC from BC"``; default: each run's policy label);
    ``policies`` keeps only those labels."""
    frames = []
    for f in files:
        df = pd.read_csv(f)
        missing = [c for c in REQUIRED if c not in df.columns]
        if missing:
            raise ValueError(f"{f}: not a drivesim-eval cell table (no column {', '.join(missing)})")
        if policies is not None:
            df = df[df.policy.isin(policies)]
        df = df.assign(run=Path(f).stem + ":" + df.policy, group=group if group else df.policy)
        frames.append(df)
    cells = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=[*REQUIRED, "run", "group"])
    if cells.empty:
        raise ValueError("no evaluation rows in " + ", ".join(map(str, files)) +
                         (f" for policies {list(policies)}" if policies is not None else ""))
    return cells


def per_run(cells: pd.DataFrame) -> pd.DataFrame:
    """One row per (group, run, town): route completion per start and over the starts,
    collision-free fraction and driving score (episode-weighted), episodes."""
    rows, shares = [], _shares(cells)
    for (group, run, town), c in cells.groupby(["group", "run", "town"], sort=False):
        w = c.episodes.astype(float)
        row = {"group": group, "run": run, "town": town}
        # a start point 1-4, or a suite route's id (drivesim-eval --suite writes a cell per route)
        row.update({f"start{int(s) if str(s).isdigit() else s}": float(rc)
                    for s, rc in zip(c.start, c.route_completion)})
        row.update(route_completion=float((c.route_completion * w).sum() / w.sum()),
                   collision_free=float((c.collision_free * w).sum() / w.sum()),
                   driving_score=float((c.driving_score * w).sum() / w.sum()), episodes=int(w.sum()))
        row.update({k: float((c[k] * w).sum() / w.sum()) for k in shares})
        rows.append(row)
    return pd.DataFrame(rows)


def across_runs(runs: pd.DataFrame) -> pd.DataFrame:
    """One row per (group, town): runs, mean / std / min of route completion, collision-free and
    driving score over the runs (std is 0 for a single run)."""
    rows = []
    for (group, town), r in runs.groupby(["group", "town"], sort=False):
        row = {"group": group, "town": town, "runs": len(r)}
        for k in ("route_completion", "collision_free", "driving_score", *_shares(runs)):
            row.update({f"{k}_mean": r[k].mean(), f"{k}_std": r[k].std(ddof=1) if len(r) > 1 else 0.0,
                        f"{k}_min": r[k].min(), f"{k}_max": r[k].max()})
        rows.append(row)
    return pd.DataFrame(rows)


def seed_tables_markdown(runs: pd.DataFrame, summary: pd.DataFrame) -> str:
    """Both tables as Markdown."""
    starts = sorted(c for c in runs.columns if c.startswith("start"))
    shares = _shares(runs)
    titles = "".join(f" {SHARE_TITLES[k]} |" for k in shares)
    lines = ["| policy | run | town | " + " | ".join(s.replace("start", "Start ") for s in starts) +
             " | mean | collision-free | driving score |" + titles,
             "|---|---|---|" + "---|" * (len(starts) + 3 + len(shares))]
    for d in runs.to_dict("records"):  # (a route id is no identifier: itertuples would rename it)
        cells = " | ".join("" if pd.isna(d[s]) else f"{d[s]:.2f}" for s in starts)
        extra = "".join(f" {d[k]:.1%} |" for k in shares)
        lines.append(f"| {d['group']} | {d['run']} | {d['town']} | {cells} | {d['route_completion']:.1%} | "
                     f"{d['collision_free']:.0%} of {d['episodes']} | {d['driving_score']:.2f} |{extra}")
    share_titles = "".join(f" {SHARE_TITLES[k]} (mean ± std, range) |" for k in shares)
    lines += ["", "| policy | town | runs | route completion (mean ± std, worst) | collision-free (mean ± std, worst) "
              "| driving score (mean ± std) |" + share_titles,
              "|---|---|---|---|---|---|" + "---|" * len(shares)]
    for s in summary.itertuples(index=False):
        d = s._asdict()
        extra = "".join(f" {d[k + '_mean']:.1%} ± {d[k + '_std']:.1%}, "
                        f"{d[k + '_min']:.1%}–{d[k + '_max']:.1%} |" for k in shares)
        lines.append(f"| {s.group} | {s.town} | {s.runs} | {s.route_completion_mean:.1%} ± {s.route_completion_std:.1%}, "
                     f"{s.route_completion_min:.1%} | {s.collision_free_mean:.0%} ± {s.collision_free_std:.0%}, "
                     f"{s.collision_free_min:.0%} | {s.driving_score_mean:.2f} ± {s.driving_score_std:.2f} |{extra}")
    return "\n".join(lines) + "\n"
