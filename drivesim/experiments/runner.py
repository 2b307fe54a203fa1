"""Running a grid: one directory per run, resumable, each step retried, on a backend.

A run is (variant, seed) in ``<grid_dir>/<variant>/seed<seed>/``. Its steps (the variant's,
then the evaluation) run in order as subprocesses, each logging to ``step<i>.log``; a finished
step writes ``step<i>.done`` (its command and wall time), so a killed grid picks up at the first
unfinished step of each run and never redoes a finished one; a step whose command has changed
since (the grid file was edited) runs again, and so does every step after it. A step that exits non-zero is run
again up to ``retries`` times; a run whose step still fails writes ``failed.json`` (the step, its
exit code, the log) and the grid goes on with the others. ``running.json`` holds the pid of the
process driving a run (a stale one, of a killed grid, counts as not running). The grid's
``prepare`` steps run the same way in ``<grid_dir>/prepare/`` before any run that is left (none
when every run is done). A finished run's small outputs go to the grid's ledger
(``drivesim/experiments/ledger.py``), and a run the ledger holds with the same commands is done, also in a
fresh checkout without its run directory.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

from drivesim.experiments import ledger, provenance
from drivesim.experiments.config import PROGRAMS, GridConfig, canonical_commands, module_in_checkout
from drivesim.experiments.data_sources import foreign_drivers_on_disk

EVAL_DIR = "eval"  # drivesim-eval --out <run_dir>/eval: the run's evaluation tables, eval.csv and eval.md


@dataclass(frozen=True)
class Run:
    variant: str
    seed: int
    run_dir: Path

    @property
    def label(self) -> str:
        return f"{self.variant}/seed{self.seed}"


def plan(grid: GridConfig) -> list[Run]:
    """Every run of the grid, seed-major (the order the local backend starts them), so a grid
    stopped part way has the same seeds of every variant."""
    pairs = [(i, v, s) for v, cfg in grid.variants.items() for i, s in enumerate(cfg.seeds or grid.seeds)]
    return [Run(v, s, grid.grid_dir / v / f"seed{s}") for _, v, s in sorted(pairs, key=lambda p: p[0])]


def step_commands(grid: GridConfig, run: Run) -> list[list[str]]:
    """The run's commands: the variant's steps with placeholders filled, then the evaluation."""
    values = {"seed": run.seed, "run_dir": str(run.run_dir), "variant": run.variant, "grid_dir": str(grid.grid_dir)}
    variant = grid.variants[run.variant]
    commands = [[PROGRAMS[step[0]], *(arg.format(**values) for arg in step[1:])] for step in variant.steps]
    ev, policy = grid.evaluation, f"{run.variant}={variant.policy.format(**values)}"
    # a towns × starts command stays as grids recorded it: --env-id, --policy, then the cells
    cells = [] if ev.suite else ["--towns", *ev.towns, "--starts", *map(str, ev.starts), "--episodes",
                                 str(ev.episodes), "--seed", str(ev.traffic_seed), "--max-episode-steps",
                                 str(ev.max_episode_steps)]
    where = ["--suite", ev.suite] if ev.suite else ["--env-id", ev.env_id]
    commands.append([PROGRAMS["drivesim-eval"], *where, "--policy", policy, *cells,
                     "--workers", "1", "--no-progress", "--out", str(run.run_dir / EVAL_DIR)])
    return commands


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except OSError:
        return False
    return True


def step_done(d: Path, i: int, command: Sequence[str]) -> bool:
    """Whether step ``i`` in ``d`` finished with this very command (a grid file edited since, e.g.
    a changed budget or a new argument, makes the step and every later one run again)."""
    try:
        done = json.loads((d / f"step{i}.done").read_text())["command"]
        return canonical_commands([done]) == canonical_commands([command])
    except (OSError, ValueError, KeyError):
        return False


def run_state(grid: GridConfig, run: Run) -> str:
    """``done``, ``failed``, ``running`` (a live process drives it) or ``left`` (a run a stopped
    grid interrupted is left: the next ``run`` goes on with it)."""
    d = run.run_dir
    commands = step_commands(grid, run)
    if recorded(grid, run):
        return "done"
    if (d / "failed.json").is_file():
        return "failed"
    if all(step_done(d, i, c) for i, c in enumerate(commands)):
        return "done"
    marker = d / "running.json"
    if marker.is_file():
        try:
            if _alive(int(json.loads(marker.read_text())["pid"])):
                return "running"
        except (ValueError, KeyError, OSError):
            pass
    return "left"


def step_seconds(grid: GridConfig, run: Run) -> list[float]:
    """Wall seconds of each of the run's steps (the ledger's, for a run recorded there; 0 for a
    step not finished)."""
    seconds = ledger.recorded_seconds(grid, run)
    if seconds is not None and recorded(grid, run):
        return seconds
    return ledger.done_seconds(run.run_dir, len(step_commands(grid, run)))


def run_seconds(grid: GridConfig, run: Run) -> float:
    """Wall seconds of the run's finished steps."""
    return float(sum(step_seconds(grid, run)))


def run_steps(d: Path, commands: Sequence[Sequence[str]], retries: int, label: str,
               log: Callable[[str], None], outputs_dirs: Sequence[Path] = (),
               check: Callable[[Sequence[str]], str | None] | None = None, code_dir: Path | None = None
               ) -> dict | None:
    """Run the commands not yet marked done in ``d``, in order, each retried ``retries`` times;
    returns None when all are done, else the failure (step, command, exit code, log). A finished
    step's marker records the code it ran on (before it, and whether it was the same after it:
    ``outputs_dirs`` do not count as code) and the digests of the files its arguments name.
    ``check`` may refuse a step just before it runs (a reason: the run fails without retries).
    ``code_dir``: a checkout whose code the steps run (see :func:`step_argv`), else this one's."""
    changed = False
    for i, command in enumerate(commands):
        done = d / f"step{i}.done"
        if done.is_file() and not changed and step_done(d, i, command):
            continue
        if done.is_file():
            log(f"[experiment] {label}: step {i} ({command[0]}) " + ("follows a step that ran again" if changed else
                "has another command than when it ran") + "; running it again")
            done.unlink()
        changed = True
        if STOP.is_set():
            return {"step": i, "command": list(command), "stopped": True}
        refusal = check(command) if check is not None else None
        if refusal:
            log(f"[experiment] {label}: step {i} ({command[0]}) refused: {refusal}")
            return {"step": i, "command": list(command), "exit_code": None, "refused": refusal,
                    "log": str(d / f"step{i}.log")}
        argv, env = step_argv(command, code_dir)
        for attempt in range(retries + 1):
            code = provenance.code_state(outputs_dirs, code_dir)
            inputs = provenance.input_digests(command)
            t0 = time.time()
            with open(d / f"step{i}.log", "a") as out:
                out.write(f"$ {' '.join(argv)}   # attempt {attempt + 1}\n")
                out.flush()
                rc = _call(argv, out, env)
            if rc == 0:
                seconds = time.time() - t0
                unchanged = provenance.same_code(code, provenance.code_state(outputs_dirs, code_dir))
                done.write_text(json.dumps({"command": list(command), "seconds": seconds, "attempts": attempt + 1,
                                            "code": code, "code_unchanged": unchanged, "inputs": inputs}))
                break
            if STOP.is_set():  # the step was asked to stop (it saved what it could): not a failure
                log(f"[experiment] {label}: step {i} ({command[0]}) stopped (exit {rc})")
                return {"step": i, "command": list(command), "stopped": True}
            log(f"[experiment] {label}: step {i} ({command[0]}) exited {rc}"
                + (", retrying" if attempt < retries else f"; see {d / f'step{i}.log'}"))
        else:
            return {"step": i, "command": list(command), "exit_code": rc, "log": str(d / f"step{i}.log")}
    return None


def recorded(grid: GridConfig, run: Run) -> bool:
    """Whether the ledger holds ``run`` made by the commands (its own and the grid's ``prepare``,
    whose data it trained on) the grid would run now."""
    return ledger.recorded(grid, run, step_commands(grid, run), prepare_commands(grid))


def output_path(grid: GridConfig, run: Run, template: str) -> Path | None:
    """A variant's ``metrics`` / ``curve`` template filled in for ``run`` (None when not set)."""
    if not template:
        return None
    return Path(template.format(seed=run.seed, run_dir=run.run_dir, variant=run.variant, grid_dir=grid.grid_dir))


def outputs(grid: GridConfig, run: Run) -> dict[str, Path | None]:
    """A finished run's ``eval``, ``metrics`` and ``curve`` CSVs: the ledger's copies when it
    holds the run, else the run directory's (None: the variant names no such file)."""
    variant = grid.variants[run.variant]
    if recorded(grid, run):
        entry = ledger.entry_dir(grid, run)
        return {"eval": entry / ledger.EVAL_FILE, "metrics": entry / ledger.METRICS_FILE if variant.metrics else None,
                "curve": entry / ledger.CURVE_FILE if variant.curve else None}
    return {"eval": eval_csv(run.run_dir), "metrics": output_path(grid, run, variant.metrics),
            "curve": output_path(grid, run, variant.curve)}


def eval_csv(run_dir: Path) -> Path:
    """The run's evaluation CSV: ``<run_dir>/eval/eval.csv``, or ``<run_dir>/eval.csv`` where a
    pinned older checkout's drivesim-eval read ``--out`` as a file stem."""
    inside = run_dir / EVAL_DIR / "eval.csv"
    return inside if inside.is_file() or not (run_dir / "eval.csv").is_file() else run_dir / "eval.csv"


def archive(grid: GridConfig, run: Run) -> bool:
    """Record a run that finished in its run directory in the ledger (once); whether it is there now."""
    if recorded(grid, run):
        return True
    commands = step_commands(grid, run)
    d = run.run_dir
    if not all(step_done(d, i, c) for i, c in enumerate(commands)) or not eval_csv(d).is_file():
        return False
    markers = [json.loads((d / f"step{i}.done").read_text()) for i in range(len(commands))]
    variant = grid.variants[run.variant]
    ledger.record(grid, run, commands, prepare_commands(grid), eval_csv(d),
                  output_path(grid, run, variant.metrics), output_path(grid, run, variant.curve), markers)
    return True


def _data_check(grid: GridConfig, run: Run) -> Callable[[Sequence[str]], str | None] | None:
    """Refuses a step of ``run`` that reads DAgger data another policy drove (unless the variant
    says why it may: ``shared_dagger_driver``)."""
    if grid.variants[run.variant].shared_dagger_driver.strip():
        return None

    def check(command: Sequence[str]) -> str | None:
        foreign = foreign_drivers_on_disk(command, run.run_dir)
        if not foreign:
            return None
        data, driver = foreign[0]
        return (f"reads {data}, DAgger data driven by {driver}, not by this run's own policy "
                f"(say why in variants.{run.variant}.shared_dagger_driver if that is the design)")
    return check


#: set by :func:`stop` (SIGTERM to the grid): no step starts after it, and a step it interrupts
#: is neither retried nor counted as failed
STOP = threading.Event()
_RUNNING: set[subprocess.Popen] = set()
_RUNNING_LOCK = threading.Lock()


def _call(argv: Sequence[str], out: Any, env: dict | None) -> int:
    """Run one step's process to its end (tracked, so :func:`stop` can pass a signal on to it)."""
    with _RUNNING_LOCK:
        if STOP.is_set():
            return 128 + signal.SIGTERM
        proc = subprocess.Popen(list(argv), stdout=out, stderr=subprocess.STDOUT, cwd=os.getcwd(), env=env)
        _RUNNING.add(proc)
    try:
        return proc.wait()
    finally:
        with _RUNNING_LOCK:
            _RUNNING.discard(proc)


def stop(signum: int = signal.SIGTERM) -> None:
    """Stop the grid gracefully: no new step starts, and each running step gets ``signum`` (a
    training or BC step saves its checkpoint and exits; the next ``run`` goes on from it)."""
    STOP.set()
    with _RUNNING_LOCK:
        for proc in _RUNNING:
            if proc.poll() is None:
                proc.send_signal(signum)


def step_argv(command: Sequence[str], code_dir: Path | None) -> tuple[list[str], dict | None]:
    """The argv and environment of a step: ``python -m <program> ...`` in this checkout's code, or
    with ``code_dir`` (e.g. a worktree of the grid's pinned commit) first on the path and the
    working directory kept off it (``-P``), so the code is that checkout's while every path
    (run directories, ledger) stays relative to this one."""
    if code_dir is None:
        return [sys.executable, "-m", *command], None
    path = os.pathsep.join([str(Path(code_dir).resolve()), *filter(None, [os.environ.get("PYTHONPATH")])])
    return [sys.executable, "-P", "-m", module_in_checkout(command[0], code_dir), *command[1:]], \
        {**os.environ, "PYTHONPATH": path}


def execute(grid: GridConfig, run: Run, log: Callable[[str], None] = print, code_dir: Path | None = None) -> str:
    """Run the unfinished steps of ``run`` in order; returns its final state (``done``/``failed``)."""
    d = run.run_dir
    d.mkdir(parents=True, exist_ok=True)
    (d / "failed.json").unlink(missing_ok=True)  # a rerun of the grid retries a failed run
    (d / "running.json").write_text(json.dumps({"pid": os.getpid(), "started": time.time()}))
    try:
        failure = run_steps(d, step_commands(grid, run), grid.retries, run.label, log, output_dirs(grid),
                             _data_check(grid, run), code_dir)
        if failure is not None and failure.get("stopped"):
            return "stopped"
        if failure is not None:
            (d / "failed.json").write_text(json.dumps(failure))
            return "failed"
        archive(grid, run)
        log(f"[experiment] {run.label}: done, recorded in {ledger.entry_dir(grid, run)}")
        return "done"
    finally:
        (d / "running.json").unlink(missing_ok=True)


def output_dirs(grid: GridConfig) -> list[Path]:
    """The grid's own outputs (run directories, ledger): changes under them are not code changes."""
    return [grid.grid_dir, grid.results_dir]


def prepare_dir(grid: GridConfig) -> Path:
    return grid.grid_dir / "prepare"


def prepare_commands(grid: GridConfig) -> list[list[str]]:
    """The grid's ``prepare`` steps with ``{grid_dir}`` filled in."""
    return [[PROGRAMS[step[0]], *(arg.format(grid_dir=str(grid.grid_dir)) for arg in step[1:])]
            for step in grid.prepare]


def prepare(grid: GridConfig, log: Callable[[str], None] = print, code_dir: Path | None = None) -> None:
    """The grid's ``prepare`` steps (once, resumable like a run's); raises RuntimeError when one fails."""
    if not grid.prepare:
        return
    d = prepare_dir(grid)
    d.mkdir(parents=True, exist_ok=True)
    commands = prepare_commands(grid)
    ran = not all(step_done(d, i, c) for i, c in enumerate(commands))
    failure = run_steps(d, commands, grid.retries, "prepare", log, output_dirs(grid), code_dir=code_dir)
    if failure is not None and failure.get("stopped"):
        return
    if failure is not None:
        raise RuntimeError(f"prepare step {failure['step']} ({failure['command'][0]}) exited "
                           f"{failure['exit_code']}; no run started (log: {failure['log']})")
    if ran:
        entry = ledger.record_prepare(grid, d, commands)
        if entry["same_as_first"] is not True:
            log(f"[experiment] prepare ({ledger.PREPARE_FILE}): " + (
                "its models or data differ from the first making's; runs recorded before were made from other data"
                if entry["same_as_first"] is False else "made again; the first making recorded no digest to compare"))


class LocalBackend:
    """Runs go ``workers`` at a time in this machine's processes."""

    def __init__(self, workers: int):
        self.workers = workers

    def map(self, grid: GridConfig, runs: Sequence[Run], log: Callable[[str], None],
            code_dir: Path | None = None) -> dict[Run, str]:
        with ThreadPoolExecutor(max_workers=self.workers) as pool:  # each thread waits on subprocesses
            return dict(zip(runs, pool.map(lambda r: execute(grid, r, log, code_dir), runs)))


class RayBackend:
    """Each run is a Ray task asking for ``grid.cpus_per_run`` CPUs, so a Ray cluster spreads the
    grid over its machines; the run directories must be on storage they share."""

    def __init__(self, address: str | None = None):
        try:
            import ray
        except ImportError:
            raise RuntimeError("--backend ray needs Ray: pip install 'drivesim[ray]'") from None
        self.ray = ray
        if not ray.is_initialized():
            ray.init(address=address, include_dashboard=False, log_to_driver=False)

    def map(self, grid: GridConfig, runs: Sequence[Run], log: Callable[[str], None],
            code_dir: Path | None = None) -> dict[Run, str]:
        task = self.ray.remote(num_cpus=grid.cpus_per_run)(_execute_remote)
        cwd = os.getcwd()
        refs = [task.remote(grid, run, cwd, code_dir) for run in runs]
        states = self.ray.get(refs)
        for run, state in zip(runs, states):
            log(f"[experiment] {run.label}: {state}")
        return dict(zip(runs, states))


def _execute_remote(grid: GridConfig, run: Run, cwd: str, code_dir: Path | None) -> str:
    os.chdir(cwd)
    return execute(grid, run, lambda line: print(line, flush=True), code_dir)


def run_grid(grid: GridConfig, backend: LocalBackend | RayBackend, log: Callable[[str], None] = print,
             allow_dirty: bool = False, allow_other_code: bool = False, code_dir: Path | None = None
             ) -> dict[Run, str]:
    """Every run not done yet, on ``backend``; returns each run's state afterwards. Before any
    work the grid is pinned to the code its steps run (this checkout's, or ``code_dir``'s:
    :func:`experiments.provenance.pin`; a dirty tree, or code other than the pin, raises
    :class:`~experiments.provenance.ProvenanceError` unless allowed)."""
    runs = plan(grid)
    for run in runs:
        archive(grid, run)  # runs finished by a grid process killed before it could record them
    todo = [r for r in runs if run_state(grid, r) in ("left", "failed")]
    if todo:
        provenance.pin(grid.results_dir, provenance.code_state(output_dirs(grid), code_dir), allow_dirty,
                       allow_other_code)
        prepare(grid, log, code_dir)
    log(f"[experiment] {grid.name}: {len(runs)} runs, {len(runs) - len(todo)} done or running, {len(todo)} to run")
    results = backend.map(grid, todo, log, code_dir) if todo and not STOP.is_set() else {}
    return {r: results.get(r, run_state(grid, r)) for r in runs}
