"""A grid's results ledger: the small outputs of each finished run, kept where git can hold them.

A run's directory holds checkpoints, datasets and logs (gigabytes, not committed); a fresh
checkout has none of it. When a run finishes, its evaluation CSV, its ``metrics`` CSV, its
learning curve (the ``curve`` CSV's columns in :data:`CURVE_COLUMNS`) and a ``run.json``
(the exact commands and the grid's ``prepare`` commands, each step's wall time, the code each
step ran on and the digests of the files it read, the machine) are copied to ``<results_dir>/<variant>/seed<seed>/``. A run whose ledger entry was made
by the very commands the grid would run now (its own and ``prepare``'s) counts as done, so a
grid stopped on one machine resumes on a fresh clone of the repository, and its report is
rebuilt from the ledger alone.
"""
from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import time
from pathlib import Path
from typing import TYPE_CHECKING, Sequence

from drivesim.experiments.config import canonical_commands

if TYPE_CHECKING:
    from drivesim.experiments.config import GridConfig
    from drivesim.experiments.runner import Run

RUN_FILE = "run.json"
PREPARE_FILE = "prepare.json"
EVAL_FILE = "eval.csv"
METRICS_FILE = "metrics.csv"
CURVE_FILE = "curve.csv"
#: the training-log columns a learning curve keeps (the rest of an SAC ``metrics.csv`` is diagnostics)
CURVE_COLUMNS = ("iteration", "env_steps", "updates", "episodes", "return_mean", "route_completion",
                 "driving_score", "collision_free", "wall_time_s")


def entry_dir(grid: GridConfig, run: Run) -> Path:
    return grid.results_dir / run.variant / f"seed{run.seed}"


def entry(grid: GridConfig, run: Run) -> dict:
    """The ``run.json`` the ledger holds for ``run`` ({} when it holds none or it cannot be read)."""
    try:
        data = json.loads((entry_dir(grid, run) / RUN_FILE).read_text())
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def recorded(grid: GridConfig, run: Run, commands: Sequence[Sequence[str]],
             prepare: Sequence[Sequence[str]]) -> bool:
    """Whether the ledger holds this run, made by exactly ``commands`` after the ``prepare`` steps."""
    held = entry(grid, run)
    return canonical_commands(held.get("commands") or []) == canonical_commands(commands) \
        and canonical_commands(held.get("prepare") or []) == canonical_commands(prepare) \
        and (entry_dir(grid, run) / EVAL_FILE).is_file()


def recorded_seconds(grid: GridConfig, run: Run) -> list[float] | None:
    """Each step's wall time the ledger holds for ``run`` (None when it holds none)."""
    try:
        return [float(s) for s in entry(grid, run)["seconds"]]
    except (KeyError, TypeError, ValueError):
        return None


def done_seconds(d: Path, steps: int) -> list[float]:
    """The wall time in each of ``d``'s ``step<i>.done`` markers (0 where one is missing or unreadable)."""
    out = []
    for i in range(steps):
        try:
            out.append(float(json.loads((d / f"step{i}.done").read_text())["seconds"]))
        except (OSError, ValueError, KeyError, TypeError):
            out.append(0.0)
    return out


def _marker(d: Path, i: int) -> dict:
    try:
        data = json.loads((d / f"step{i}.done").read_text())
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def git_commit() -> str:
    """The checkout's short commit (``unknown`` outside git)."""
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                              check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def _machine() -> str:
    """The CPU model and count (results from machines 3x apart in speed are told apart by it)."""
    model = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{model}, {os.cpu_count()} CPUs"


def _copy_curve(source: Path, target: Path) -> None:
    with open(source, newline="") as f:
        rows = list(csv.DictReader(f))
    columns = [c for c in CURVE_COLUMNS if rows and c in rows[0]]
    with open(target, "w", newline="") as f:
        w = csv.DictWriter(f, columns, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)


def record(grid: GridConfig, run: Run, commands: Sequence[Sequence[str]], prepare: Sequence[Sequence[str]],
           eval_csv: Path, metrics_csv: Path | None, curve_csv: Path | None, markers: Sequence[dict]) -> Path:
    """Copy a finished run's small outputs into the ledger; returns its entry directory. ``markers``:
    each step's ``step<i>.done`` (wall time, the code it ran on, the digests of what it read).
    The entry is written to a temporary directory first and renamed, so a killed copy leaves none."""
    target = entry_dir(grid, run)
    tmp = target.with_name(target.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    shutil.copyfile(eval_csv, tmp / EVAL_FILE)
    if metrics_csv is not None and metrics_csv.is_file():
        shutil.copyfile(metrics_csv, tmp / METRICS_FILE)
    if curve_csv is not None and curve_csv.is_file():
        _copy_curve(curve_csv, tmp / CURVE_FILE)
    codes = [m.get("code") for m in markers]
    (tmp / RUN_FILE).write_text(json.dumps({
        "variant": run.variant, "seed": run.seed, "commands": [list(c) for c in commands],
        "prepare": [list(c) for c in prepare],
        "seconds": [round(float(m["seconds"]), 1) for m in markers],
        "commit": codes[0]["commit"] if codes and codes[0] else git_commit(),
        "code": codes, "code_unchanged": [m.get("code_unchanged") for m in markers],
        "inputs": [m.get("inputs", {}) for m in markers],
        "finished": time.strftime("%Y-%m-%d %H:%M:%S"), "machine": _machine()}, indent=1) + "\n")
    shutil.rmtree(target, ignore_errors=True)
    os.replace(tmp, target)
    return target


def record_prepare(grid: GridConfig, prepare_dir: Path, commands: Sequence[Sequence[str]]) -> dict:
    """After the grid's ``prepare`` ``commands`` ran: the SHA-256 of every model file (``*.pt``)
    they made under ``prepare_dir`` and the content digest of every ``--out`` they wrote
    (:func:`~drivesim.experiments.provenance.path_digest`: data made again digests the same),
    appended to ``<results_dir>/prepare.json``. A grid resumed on another clone makes them again;
    ``same_as_first`` says whether the digests equal the first making's by the same commands
    (True or False), or None when the two share no digest to compare."""
    from drivesim.experiments.provenance import file_digest, path_digest

    files = {str(p.relative_to(prepare_dir)): file_digest(p) for p in sorted(prepare_dir.rglob("*.pt"))}
    outputs = {c[i + 1]: path_digest(Path(c[i + 1])) for c in commands for i in range(len(c) - 1)
               if c[i] == "--out" and Path(c[i + 1]).exists()}
    path = grid.results_dir / PREPARE_FILE
    try:
        history = json.loads(path.read_text())
    except (OSError, ValueError):
        history = []
    commands = [list(c) for c in commands]
    first = next((h for h in history if canonical_commands(h.get("commands") or []) == canonical_commands(commands)),
                 None)
    seconds = [round(x, 1) for x in done_seconds(prepare_dir, len(commands))]
    codes = [_marker(prepare_dir, i).get("code") for i in range(len(commands))]
    entry = {"commands": commands, "files": files, "outputs": outputs, "seconds": seconds, "commit": git_commit(),
             "code": codes, "finished": time.strftime("%Y-%m-%d %H:%M:%S"), "machine": _machine(),
             "same_as_first": True if first is None else same_making(first, files, outputs)}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps([*history, entry], indent=1) + "\n")
    return entry


def same_making(first: dict, files: dict[str, str], outputs: dict[str, str | None]) -> bool | None:
    """Whether a making's model digests and data digests equal ``first``'s where both recorded
    them; None when there is nothing to compare (the first recorded no data digest, say)."""
    compared = []
    if first.get("files") or files:
        compared.append(first.get("files") == files)
    common = sorted(set(first.get("outputs") or {}) & set(outputs))
    compared += [first["outputs"][k] == outputs[k] for k in common]
    return all(compared) if compared else None


def prepare_history(grid: GridConfig, commands: Sequence[Sequence[str]] | None = None) -> list[dict]:
    """Every recorded making of the prepare outputs (by ``commands`` only, when given), oldest first."""
    try:
        history = json.loads((grid.results_dir / PREPARE_FILE).read_text())
    except (OSError, ValueError):
        return []
    return [h for h in history
            if commands is None or canonical_commands(h.get("commands") or []) == canonical_commands(commands)]
