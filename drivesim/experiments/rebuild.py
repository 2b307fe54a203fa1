"""Make a recorded run's models again where its run directory was lost (a new machine, a wiped
disk), so another grid can read them: the run's training steps run again on the code they ran on,
and the result is checked against the ledger. A model whose bytes are the recorded ones is the
same model. One whose bytes differ (a file may record its own wall time) is driven again by the
run's own evaluation command: it is the same driver only if that evaluation's table repeats the
ledger's exactly, else the rebuild says which file differs and fails.

A step that is not deterministic (several threads, a Ray collection) makes another model: the
rebuild then fails, and a grid reading that model would read one nobody evaluated.
"""
from __future__ import annotations

import csv
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from drivesim.experiments import ledger, provenance, runner
from drivesim.experiments.config import GridConfig
from drivesim.experiments.runner import Run


@dataclass
class Rebuilt:
    """What the rebuild of one run came to: ``state`` is ``present`` (its files are there, with
    the recorded digests), ``rebuilt`` (made again, the same digests), ``repeats`` (made again,
    other bytes, and its evaluation repeats the ledger's table), ``differs`` (its evaluation does
    not: ``differing`` names the files whose digest is not the recorded one), ``failed`` /
    ``stopped`` (a step did not finish) or ``nothing`` (the variant trains nothing)."""

    run: Run
    state: str
    differing: dict[str, tuple[str | None, str]]
    #: where the evaluation driven again differs from the ledger's: one line per cell
    table_changes: tuple[str, ...] = ()

    @property
    def ok(self) -> bool:
        return self.state in ("present", "rebuilt", "repeats", "nothing")


def made_files(grid: GridConfig, run: Run) -> dict[str, str]:
    """``{path: digest}`` of what the run's evaluation read from its own run directory, as the
    ledger recorded it (the models its training steps made; data from elsewhere is not rebuilt)."""
    entry = ledger.entry(grid, run)
    inputs = entry.get("inputs") or []
    read = inputs[-1] if inputs and isinstance(inputs[-1], dict) else {}
    root = Path(run.run_dir).resolve()
    return {p: d for p, d in read.items() if Path(p).resolve().is_relative_to(root)}


def _differing(files: dict[str, str]) -> dict[str, tuple[str | None, str]]:
    """The files whose digest now is not the recorded one: ``{path: (now, recorded)}``."""
    now = {p: provenance.path_digest(Path(p)) if Path(p).exists() else None for p in files}
    return {p: (now[p], d) for p, d in files.items() if now[p] != d}


def rebuild_run(grid: GridConfig, run: Run, log: Callable[[str], None] = print,
                code_dir: Path | None = None) -> Rebuilt:
    """Run ``run``'s training steps again where their outputs are missing or differ from the
    ledger, then compare the digests. Raises ``ValueError`` for a run the ledger does not hold
    as made by the grid's commands (there is nothing recorded to rebuild against)."""
    if not runner.recorded(grid, run):
        raise ValueError(f"{run.label}: the ledger holds no finished run made by the grid's commands")
    training = runner.step_commands(grid, run)[:-1]
    files = made_files(grid, run)
    if not training or not files:
        return Rebuilt(run, "nothing", {})
    if not _differing(files):
        return Rebuilt(run, "present", {})
    d = Path(run.run_dir)
    d.mkdir(parents=True, exist_ok=True)
    for i in range(len(training)):  # a marker left from the lost or a differing make is not trusted
        (d / f"step{i}.done").unlink(missing_ok=True)
    failure = runner.run_steps(d, training, grid.retries, run.label, log, runner.output_dirs(grid),
                                code_dir=code_dir)
    if failure is not None:
        return Rebuilt(run, "stopped" if failure.get("stopped") else "failed", {})
    differing = _differing(files)
    if not differing:
        return Rebuilt(run, "rebuilt", {})
    log(f"[rebuild] {run.label}: other bytes than recorded ({', '.join(differing)}); driving its evaluation again")
    evaluation = len(training)
    (d / f"step{evaluation}.done").unlink(missing_ok=True)
    shutil.rmtree(d / runner.EVAL_DIR, ignore_errors=True)  # a table of another model is no evidence
    failure = runner.run_steps(d, runner.step_commands(grid, run), grid.retries, run.label, log,
                                runner.output_dirs(grid), code_dir=code_dir)
    if failure is not None:
        return Rebuilt(run, "stopped" if failure.get("stopped") else "failed", differing)
    changes = table_changes(ledger.entry_dir(grid, run) / ledger.EVAL_FILE, runner.eval_csv(d))
    return Rebuilt(run, "differs" if changes else "repeats", differing, tuple(changes))


SCORES = ("driving_score", "route_completion")


def table_changes(recorded: Path, again: Path) -> list[str]:
    """The cells (``town start``) whose row in ``again`` is not the ``recorded`` one, each with the
    change of its scores; [] when the two tables are the same row for row."""
    def rows(path: Path) -> dict[tuple[str, str], dict[str, str]]:
        with open(path, newline="") as f:
            return {(r["town"], r["start"]): r for r in csv.DictReader(f)}

    before, after = rows(recorded), rows(again)
    changes = []
    for cell in sorted(set(before) | set(after)):
        b, a = before.get(cell), after.get(cell)
        if a == b:
            continue
        if a is None or b is None:
            changes.append(f"{' '.join(cell)}: {'missing' if a is None else 'not recorded'}")
            continue
        deltas = [f"{k} {float(a[k]) - float(b[k]):+.4f}" for k in SCORES if k in a and k in b]
        changes.append(f"{' '.join(cell)}: " + (", ".join(deltas) or "other columns"))
    return changes


def to_rebuild(grid: GridConfig, labels: list[str] | None = None) -> list[Run]:
    """The runs to rebuild: those named by ``labels`` (``variant/seed<k>``), else every run the
    ledger holds. Raises ``ValueError`` naming a label that is not one of the grid's runs."""
    runs = runner.plan(grid)
    if not labels:
        return [r for r in runs if runner.recorded(grid, r)]
    by_label = {r.label: r for r in runs}
    for label in labels:
        if label not in by_label:
            raise ValueError(f"--runs: {label} is not a run of {grid.name} (e.g. {runs[0].label})")
    return [by_label[label] for label in labels]
