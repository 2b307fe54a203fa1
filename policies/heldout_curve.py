"""A training run's held-out learning curve: its saved checkpoints driven on towns it never trained
on, against the env steps each had taken.

The training log (``metrics.csv``) follows the training episodes; this asks what each checkpoint
does where it has not been, as Stable-Baselines3's ``EvalCallback`` does during training, but after
the fact from the checkpoints a run keeps (``train.keep_checkpoints: 0``), so training pays nothing
for it and the points can be driven in chunks: a point whose table is written is never driven again.

A run that has not reached its budget (``experiment.iterations`` of its ``config.yaml``) is
*unfinished*: its points are drawn and listed, never counted in the summary across runs.
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import yaml

#: a point's cell table, once written, marks it done
POINT_STEM = "step_{:09d}"
#: the baselines' cell tables, ``<out>/baselines/<name>.csv``
BASELINE_DIR = "baselines"


@dataclass(frozen=True)
class Checkpoint:
    path: Path
    iteration: int
    env_steps: int


@dataclass(frozen=True)
class Run:
    """A run directory: its config, its checkpoints (oldest first) and whether it reached its budget."""

    label: str
    directory: Path
    config: dict[str, Any]
    checkpoints: tuple[Checkpoint, ...]

    @property
    def budget_iterations(self) -> int:
        return int(self.config.get("experiment", {}).get("iterations", 0))

    @property
    def finished(self) -> bool:
        return bool(self.checkpoints) and self.checkpoints[-1].iteration >= self.budget_iterations


class CurveError(ValueError):
    """A run directory or an option the curve cannot use (the message names it)."""


def read_run(label: str, directory: str | os.PathLike) -> Run:
    """The run at ``directory``: ``config.yaml`` (written by ``drivesim-train``) and its checkpoints,
    each with the env steps it records."""
    from policies.rl import checkpoint as ckpt

    d = Path(directory)
    config_path = d / "config.yaml"
    if not config_path.is_file():
        raise CurveError(f"{d}: no config.yaml: not a drivesim-train run directory")
    config = yaml.safe_load(config_path.read_text()) or {}
    files = ckpt.list_checkpoints(d / "checkpoints")
    if not files:
        raise CurveError(f"{d}: no checkpoints in {d / 'checkpoints'}")
    points = []
    for path in files:
        try:
            payload = ckpt.load(path)
        except ckpt.CheckpointError as e:  # a torn file: the run's other points still stand
            print(f"curve: skipping {e}", flush=True)
            continue
        points.append(Checkpoint(path, int(payload["iteration"]), int(payload["total_env_steps"])))
    if not points:
        raise CurveError(f"{d}: no readable checkpoint")
    return Run(label, d, config, tuple(points))


def pick(checkpoints: Sequence[Checkpoint], every: int | None) -> list[Checkpoint]:
    """Every checkpoint (``every`` None), else the first at or past each multiple of ``every`` env
    steps, and always the newest (the run's end, or where it stands)."""
    if every is None:
        return list(checkpoints)
    chosen: list[Checkpoint] = []
    mark = every
    for c in checkpoints:
        if c.env_steps >= mark:
            chosen.append(c)
            mark = (c.env_steps // every + 1) * every
    if checkpoints and (not chosen or chosen[-1] != checkpoints[-1]):
        chosen.append(checkpoints[-1])
    return chosen


@dataclass(frozen=True)
class Grid:
    """Where the points drive: the env and its towns × starts."""

    env_id: str
    towns: tuple[str, ...]
    starts: tuple[Any, ...]
    episodes: int
    seed: int
    max_episode_steps: int | None

    def as_dict(self) -> dict[str, Any]:
        return {"env_id": self.env_id, "towns": list(self.towns), "starts": list(self.starts),
                "episodes": self.episodes, "seed": self.seed, "max_episode_steps": self.max_episode_steps}


def run_grid(run: Run, towns: Sequence[str] | None, starts: Sequence[Any] | None, episodes: int | None,
             seed: int, max_episode_steps: int | None) -> Grid:
    """The grid given, each part not given taken from the run's ``eval:`` section."""
    ev = run.config.get("eval") or {}
    env = run.config.get("env") or {}
    towns = list(towns or ev.get("towns") or [])
    if not towns:
        raise CurveError(f"{run.directory}: its config has no eval.towns: give --towns")
    return Grid(str(env.get("id", "DriveSim-LaneKeep-v0")), tuple(towns), tuple(starts or ev.get("starts") or [1]),
                int(episodes or ev.get("episodes") or 1), seed,
                max_episode_steps or ev.get("max_episode_steps"))


def seen_towns(checkpoint: Path, towns: Sequence[str]) -> list[str]:
    """The towns of ``towns`` the checkpoint (with its BC start and prior data) trained or was
    selected on; every town when nothing is recorded."""
    from policies.exposure import town_seen, training_exposure

    exposure = training_exposure(str(checkpoint))
    return [t for t in towns if exposure is None or town_seen(exposure, t)]


def point_file(out: Path, run: Run, c: Checkpoint) -> Path:
    return out / run.label / (POINT_STEM.format(c.env_steps) + ".csv")


def drive_point(run: Run, c: Checkpoint, grid: Grid, out: Path, workers: int, show_progress: bool) -> Path:
    """Drive one checkpoint over the grid and write its tables; the CSV lands last, atomically, so a
    point killed mid-way is driven again on the next call."""
    return _drive(run.label, str(c.path), grid, point_file(out, run, c), workers, show_progress)


def baseline_file(out: Path, name: str) -> Path:
    return out / BASELINE_DIR / f"{name}.csv"


def baseline_names(run: Run) -> list[str]:
    """The run's ``eval.baselines`` (``drivesim-train``'s default: random and expert)."""
    return [str(b) for b in (run.config.get("eval") or {}).get("baselines", ())]


def drive_baseline(name: str, grid: Grid, out: Path, workers: int, show_progress: bool) -> Path:
    """Drive a baseline (``expert``, ``random``) once over the grid, its step cap included: the
    expert's row is the ceiling a run's points can reach on this grid."""
    return _drive(name, name, grid, baseline_file(out, name), workers, show_progress)


def _drive(label: str, spec_text: str, grid: Grid, target: Path, workers: int, show_progress: bool) -> Path:
    from drivesim.evaluation import evaluate_policies, write_tables
    from policies.evaluation import resolve_policy

    spec = resolve_policy(spec_text, "cpu", grid.seed)
    kwargs = {"max_episode_steps": grid.max_episode_steps} if grid.max_episode_steps else {}
    results = evaluate_policies({label: spec}, grid.env_id, list(grid.towns), list(grid.starts), grid.episodes,
                                kwargs, grid.seed, show_progress=show_progress, workers=workers)
    expected = len(grid.towns) * len(grid.starts) * grid.episodes
    if len(results.get(label, [])) < expected:
        raise CurveError(f"{spec_text}: drove {len(results.get(label, []))} of {expected} episodes (error above)")
    target.parent.mkdir(parents=True, exist_ok=True)
    md, csv = write_tables(results, list(grid.towns), list(grid.starts), target.with_suffix(".partial"))
    os.replace(md, target.with_suffix(".md"))
    os.replace(csv, target)
    return target


def start_record(out: Path, grid: Grid, runs: Sequence[Run]) -> None:
    """Write ``curve.json`` (the grid, each run's directory), or refuse an ``--out`` that holds
    another grid or another run under a label."""
    path = out / "curve.json"
    header = {"grid": grid.as_dict(), "runs": {r.label: str(r.directory.resolve()) for r in runs}}
    if path.is_file():
        old = json.loads(path.read_text())
        if old["grid"] != header["grid"]:
            raise CurveError(f"--out {out}: holds points of another grid ({old['grid']}); use another --out")
        for label, where in header["runs"].items():
            if old["runs"].get(label, where) != where:
                raise CurveError(f"--out {out}: label {label!r} was {old['runs'][label]} there; use another label")
        header["runs"] = {**old["runs"], **header["runs"]}
    out.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(header, indent=1))
    os.replace(tmp, path)
