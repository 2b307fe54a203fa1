"""Run outputs a person can look at: TensorBoard scalars, a metrics CSV, a learning-curve PNG."""
from __future__ import annotations

import csv
import math
import os
from pathlib import Path
from typing import Any, Mapping

COLUMNS = ["iteration", "env_steps", "updates", "episodes", "return_mean", "episode_length",
           "route_completion", "driving_score", "collision_free", "critic_loss", "actor_loss",
           "alpha", "entropy", "q", "env_steps_per_s", "train_steps_per_s", "updates_per_s", "nan_skips_critic",
           "nan_skips_actor", "wall_time_s"]


class RunLogger:
    """Writes one row per logged iteration to TensorBoard (``tb/``) and ``metrics.csv``."""

    def __init__(self, log_dir: str | os.PathLike, resume_iteration: int | None = None) -> None:
        from torch.utils.tensorboard import SummaryWriter  # same writer rsl_rl's Logger uses

        self.dir = Path(log_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.csv_path = self.dir / "metrics.csv"
        self.png_path = self.dir / "learning_curve.png"
        self.writer = SummaryWriter(log_dir=str(self.dir / "tb"), flush_secs=10)
        if resume_iteration is not None and self.csv_path.exists():
            # rows written after the checkpoint we resume from describe lost work: drop them
            rows = [r for r in read_csv(self.csv_path) if int(float(r["iteration"])) <= resume_iteration]
            self._rewrite(rows)
        elif not self.csv_path.exists() or resume_iteration is None:
            self._rewrite([])

    def _rewrite(self, rows: list[dict[str, Any]]) -> None:
        tmp = self.csv_path.with_suffix(".csv.tmp")
        with open(tmp, "w", newline="") as f:
            w = csv.DictWriter(f, COLUMNS)
            w.writeheader()
            w.writerows(rows)
        os.replace(tmp, self.csv_path)

    def log(self, row: Mapping[str, Any]) -> None:
        step = int(row["env_steps"])
        for k, v in row.items():
            if k not in ("iteration", "env_steps") and isinstance(v, (int, float)) and math.isfinite(v):
                group = "Episode" if k in ("return_mean", "episode_length", "route_completion", "driving_score",
                                           "collision_free", "episodes") else "Train"
                self.writer.add_scalar(f"{group}/{k}", v, step)
        with open(self.csv_path, "a", newline="") as f:
            csv.DictWriter(f, COLUMNS).writerow({k: row.get(k, "") for k in COLUMNS})

    def plot(self) -> Path | None:
        """Learning curve (return and route completion over env steps) from the CSV."""
        rows = read_csv(self.csv_path)
        return plot_learning_curve(rows, self.png_path) if rows else None

    def close(self) -> None:
        self.writer.close()


def read_csv(path: str | os.PathLike) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _floats(rows: list[dict[str, str]], key: str) -> tuple[list[float], list[float]]:
    xs, ys = [], []
    for r in rows:
        if r.get(key) not in ("", None) and r.get("env_steps") not in ("", None):
            xs.append(float(r["env_steps"]))
            ys.append(float(r[key]))
    return xs, ys


def plot_learning_curve(rows: list[dict[str, str]], path: str | os.PathLike) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = [("return_mean", "episode return (mean of last episodes)"), ("route_completion", "route completion"),
            ("critic_loss", "critic loss")]
    keys = [(k, t) for k, t in keys if _floats(rows, k)[0]]
    fig, axes = plt.subplots(len(keys) or 1, 1, figsize=(7, 2.6 * max(1, len(keys))), sharex=True, squeeze=False)
    for ax, (k, title) in zip(axes[:, 0], keys):
        xs, ys = _floats(rows, k)
        ax.plot(xs, ys, lw=1.5)
        ax.set_ylabel(title, fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("env steps")
    fig.tight_layout()
    tmp = Path(path).with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=100)
    plt.close(fig)
    os.replace(tmp, path)
    return Path(path)
