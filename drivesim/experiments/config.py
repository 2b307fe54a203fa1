"""An experiment grid as a typed config: variants × training seeds × evaluation cells.

A variant is a list of steps, each one drivesim program with its arguments, in order (for
example a BC pretraining, then an SAC fine-tune); its ``policy`` names what the evaluation
drives. Arguments may use the placeholders ``{seed}``, ``{run_dir}``, ``{variant}`` and
``{grid_dir}``. The grid's ``prepare`` steps (``{grid_dir}`` only) run once before any run, e.g.
to record a held-out dataset every variant validates on. Only drivesim's own programs can be steps, run as ``python -m drivesim.cli.<module>``:
a grid file never names a program or code to run.

    name: demo
    seeds: [1, 2, 3]
    evaluation: {env_id: DriveSim-LaneKeep-v0, towns: [Town01, Town02], starts: [1, 2, 3, 4],
                 traffic_seed: 100, episodes: 2, max_episode_steps: 3000, train_cells: [[Town01, 1]]}
    variants:
      bc:
        steps:
          - [drivesim-pretrain, --dataset, drivesim, --data, data/lk, --out, "{run_dir}/bc", "seed={seed}"]
        policy: "{run_dir}/bc/bc.pt"
"""
from __future__ import annotations

import re
import string
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Sequence

import yaml

from drivesim.experiments.data_sources import foreign_dagger_data
from scenes.configtools import config_error, from_dict, require

#: the programs a step may run, and their modules (``python -m``)
PROGRAMS = {"drivesim-pretrain": "drivesim.cli.pretrain", "drivesim-train": "drivesim.cli.train",
            "drivesim-eval": "drivesim.cli.eval", "drivesim-render": "drivesim.cli.render"}
#: the same modules before the programs moved under ``drivesim.cli``: older ledgers and pinned
#: checkouts name them so, and a grid pinned to such a commit must go on with them
LEGACY_MODULES = {"tools." + module.rpartition(".")[2]: module for module in PROGRAMS.values()}


def canonical_commands(commands: Iterable[Sequence[str]]) -> list[list[str]]:
    """``commands`` with a legacy module name read as today's, so a run recorded before the move
    compares equal to the same run now."""
    return [[LEGACY_MODULES.get(c[0], c[0]), *c[1:]] if c else [] for c in commands]


def module_in_checkout(module: str, code_dir: Path | None) -> str:
    """The name ``module`` has in the checkout ``code_dir`` (an older one keeps its programs in a
    top-level ``tools`` package)."""
    if code_dir is None or (Path(code_dir) / "drivesim" / "cli").is_dir():
        return module
    return next((old for old, new in LEGACY_MODULES.items() if new == module), module)
PLACEHOLDERS = ("seed", "run_dir", "variant", "grid_dir")
NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")


@dataclass
class EvaluationConfig:
    """The cells every run is evaluated on: towns × starts, ``episodes`` traffic seeds each
    (``traffic_seed``, ``traffic_seed + 1``, ...). ``train_cells`` are marked in the tables.
    ``suite`` (a benchmark suite, ``dev`` / ``test`` or a file) replaces the towns × starts: its
    routes, weathers and traffic seeds are fixed by the suite, each route is a cell, and no cell is
    a training cell (a suite is held out; ``drivesim-eval --suite`` refuses a policy that saw it)."""

    env_id: str = "DriveSim-LaneKeep-v0"
    towns: tuple[str, ...] = ("Town01",)
    starts: tuple[int, ...] = (1, 2, 3, 4)
    traffic_seed: int = 100
    episodes: int = 2
    max_episode_steps: int = 3000
    train_cells: tuple[tuple[str, int], ...] = ()
    suite: str = ""

    def validate(self, prefix: str) -> None:
        if self.suite:
            from drivesim.evaluation.suite import load_suite

            require(not self.train_cells, f"{prefix}.train_cells", "a suite is held out: it has no training cells")
            try:
                load_suite(self.suite)
            except (ValueError, OSError) as e:
                raise config_error(f"{prefix}.suite", str(e)) from None
        require(bool(self.towns), f"{prefix}.towns", "must not be empty")
        for i, start in enumerate(self.starts):
            require(1 <= start <= 4, f"{prefix}.starts[{i}]", f"must be 1-4, got {start}")
        require(self.episodes >= 1, f"{prefix}.episodes", f"must be >= 1, got {self.episodes}")
        require(self.max_episode_steps >= 1, f"{prefix}.max_episode_steps",
                f"must be >= 1, got {self.max_episode_steps}")


@dataclass
class VariantConfig:
    """One row of the tables: its steps (program + arguments each) and the policy to evaluate
    (a checkpoint, run dir or BC file, or ``expert`` / ``random``). ``seeds`` replaces the
    grid's (e.g. ``[0]`` for a reference row that nothing trains). ``metrics`` names a CSV a step
    writes (e.g. ``{run_dir}/bc/metrics.csv``); its last row goes into the report's offline table.
    ``curve`` names a training log (an SAC run's ``{run_dir}/sac/metrics.csv``) for the report's
    learning curves. ``shared_dagger_driver``: why this variant may train on DAgger data another
    policy drove (refused without it: :mod:`experiments.data_sources`). ``sweep``: ``[model, value]``,
    the variant as one point of a curve along the grid's ``sweep_axis`` (e.g. ``[fusion, 16]``)."""

    policy: str
    steps: tuple[tuple[str, ...], ...] = ()
    seeds: tuple[int, ...] | None = None
    metrics: str = ""
    curve: str = ""
    shared_dagger_driver: str = ""
    sweep: tuple[str, float] | tuple[()] = ()

    def validate(self, prefix: str) -> None:
        require(not self.sweep or (len(self.sweep) == 2 and isinstance(self.sweep[0], str) and bool(self.sweep[0])
                                   and isinstance(self.sweep[1], (int, float)) and self.sweep[1] > 0),
                f"{prefix}.sweep", f"must be [model, value > 0], got {list(self.sweep)}")
        _check_steps(self.steps, f"{prefix}.steps", PLACEHOLDERS)
        _check_template(self.policy, f"{prefix}.policy")
        _check_template(self.metrics, f"{prefix}.metrics")
        _check_template(self.curve, f"{prefix}.curve")
        require(self.seeds is None or (bool(self.seeds) and len(set(self.seeds)) == len(self.seeds)), f"{prefix}.seeds",
                f"must be distinct and not empty, got {self.seeds}")


@dataclass
class GridConfig:
    """A grid: ``variants`` × ``seeds`` runs, each evaluated on ``evaluation``'s cells; run
    directories under ``out`` (default ``runs/experiments/<name>``); each finished run's small
    outputs are kept in the ledger under ``results`` (default ``<out>/results``; a shipped grid
    names a folder of the repository, so its results are committed and survive a fresh clone).
    ``workers`` runs go at once on the local backend; ``cpus_per_run`` is what a run asks of a
    Ray cluster. A failed step is retried ``retries`` times. ``sweep_axis`` names what the
    variants' ``sweep`` values measure (the report draws each model's curve along it)."""

    name: str
    variants: dict[str, VariantConfig]
    seeds: tuple[int, ...] = (1, 2, 3)
    evaluation: EvaluationConfig = field(default_factory=EvaluationConfig)
    prepare: tuple[tuple[str, ...], ...] = ()
    out: str = ""
    results: str = ""
    workers: int = 1
    cpus_per_run: float = 1.0
    retries: int = 1
    sweep_axis: str = ""

    def validate(self, prefix: str = "") -> None:
        at = f"{prefix}." if prefix else ""
        require(NAME.fullmatch(self.name) is not None, f"{at}name", "letters, digits, '_', '.', '-' only")
        require(bool(self.variants), f"{at}variants", "must name at least one variant")
        self.evaluation.validate(f"{at}evaluation")  # nested configs are built unvalidated
        _check_steps(self.prepare, f"{at}prepare", ("grid_dir",))
        for name, variant in self.variants.items():
            require(NAME.fullmatch(name) is not None, f"{at}variants.{name}", "letters, digits, '_', '.', '-' only")
            foreign = foreign_dagger_data(self.prepare, variant.steps)
            if foreign and not variant.shared_dagger_driver.strip():
                i, data, driver = foreign[0]
                raise config_error(f"{at}variants.{name}.steps[{i}]",
                                   f"trains on {data}, DAgger data driven by {driver}, not by this run's own "
                                   "policy: drive it with a policy under {run_dir}, or say why in "
                                   f"variants.{name}.shared_dagger_driver")
        require(bool(self.seeds) and len(set(self.seeds)) == len(self.seeds), f"{at}seeds",
                f"must be distinct and not empty, got {list(self.seeds)}")
        require(self.workers >= 1, f"{at}workers", f"must be >= 1, got {self.workers}")
        require(self.cpus_per_run > 0, f"{at}cpus_per_run", f"must be > 0, got {self.cpus_per_run}")
        require(0 <= self.retries <= 5, f"{at}retries", f"must be in [0, 5], got {self.retries}")
        swept = [name for name, v in self.variants.items() if v.sweep]
        first = swept[0] if swept else ""
        require(not swept or bool(self.sweep_axis), f"{at}sweep_axis",
                f"must name what variants.{first}.sweep measures (e.g. 'training towns')")
        require(swept or not self.sweep_axis, f"{at}sweep_axis", "no variant has a sweep: give some a [model, value]")

    @property
    def grid_dir(self) -> Path:
        return Path(self.out or f"runs/experiments/{self.name}")

    @property
    def results_dir(self) -> Path:
        return Path(self.results) if self.results else self.grid_dir / "results"


def _check_steps(steps: tuple[tuple[str, ...], ...], key: str, placeholders: tuple[str, ...]) -> None:
    for i, step in enumerate(steps):
        require(len(step) >= 1 and step[0] in PROGRAMS, f"{key}[{i}]",
                f"must start with one of {', '.join(PROGRAMS)}, got {step[0] if step else 'nothing'!r}")
        for j, arg in enumerate(step):
            _check_template(arg, f"{key}[{i}][{j}]", placeholders)


def _check_template(text: str, key: str, placeholders: tuple[str, ...] = PLACEHOLDERS) -> None:
    try:
        names = [f for _, f, _, _ in string.Formatter().parse(text) if f is not None]
    except ValueError as e:
        raise config_error(key, f"bad placeholder in {text!r} ({e})") from None
    bad = [n for n in names if n not in placeholders]
    require(not bad, key, f"unknown placeholder {{{bad[0] if bad else ''}}} (valid: "
            + ", ".join(f"{{{p}}}" for p in placeholders) + ")")


def grid_config(data: Any) -> GridConfig:
    """A validated :class:`GridConfig` from a mapping (unknown keys and wrong types named)."""
    if not isinstance(data, dict):
        raise config_error("grid", f"expected a mapping, got {type(data).__name__}")
    variants = data.get("variants")
    if not isinstance(variants, dict):
        raise config_error("variants", "expected a mapping of variant names to {policy, steps}")
    built = {name: from_dict(VariantConfig, v, f"variants.{name}") for name, v in variants.items()}
    return from_dict(GridConfig, {**data, "variants": built})


def load_grid(path: str | Path) -> GridConfig:
    """Read a grid YAML (a path, or a shipped name under ``drivesim/experiments/grids``)."""
    p = Path(path)
    if not p.is_file():
        shipped = Path(__file__).resolve().parent / "grids" / (p.name if p.suffix == ".yaml" else f"{p.name}.yaml")
        if not shipped.is_file():
            raise config_error(str(path), "neither a file nor a shipped grid")
        p = shipped
    try:
        data = yaml.safe_load(p.read_text())
    except yaml.YAMLError as e:
        raise config_error(str(p), f"not valid YAML ({str(e).splitlines()[0]})") from None
    return grid_config(data)
