"""Whose states a grid's DAgger data holds: each variant must learn from data its own policy drove.

A ``drivesim-render dataset`` step with ``driver.policy=P`` records DAgger data: the states are
the ones ``P`` drove into (the expert labels them). A variant that trains on data some other
policy drove (the grid's shared BC model, another variant's) learns another policy's mistakes,
which confounds a comparison of variants. So a variant's steps may read DAgger data only when its
driver is a policy of that very run (``{run_dir}/...``); ``shared_dagger_driver`` on the variant
names a deliberate other design (its text goes into the report), and nothing else admits one.
The grid config is checked when it loads (:func:`foreign_dagger_data`); data from outside the
grid is checked from its ``dataset.yaml`` just before a step reads it (:func:`foreign_drivers_on_disk`).
"""
from __future__ import annotations

from pathlib import Path
from typing import Iterable, Sequence

import yaml

#: the arguments through which a step reads datasets
_DATA_KEYS = ("train.prior_data.paths=",)


def _value(step: Sequence[str], flag: str) -> str | None:
    for i, arg in enumerate(step[:-1]):
        if arg == flag:
            return step[i + 1]
    return None


def dagger_drivers(steps: Iterable[Sequence[str]]) -> dict[str, str]:
    """``{dataset folder: driver policy}`` of the dataset steps among ``steps`` that a policy drives."""
    out = {}
    for step in steps:
        if len(step) < 2 or step[0] != "drivesim-render" or step[1] != "dataset":
            continue
        driver = next((a.split("=", 1)[1] for a in step if a.startswith("driver.policy=")), "")
        target = _value(step, "--out")
        if driver and target:
            out[target.rstrip("/")] = driver
    return out


def datasets_read(step: Sequence[str]) -> list[str]:
    """The dataset folders a step reads: ``--data`` arguments and the prior-data paths."""
    out = []
    reading = False
    for arg in step[1:]:
        if arg == "--data":
            reading = True
            continue
        if arg.startswith("-"):
            reading = False
        elif reading:
            out.append(arg.rstrip("/"))
        for key in _DATA_KEYS:
            if arg.startswith(key):
                out += [v.strip().rstrip("/") for v in arg[len(key):].strip("[]").split(",") if v.strip()]
    return out


def foreign_dagger_data(prepare: Iterable[Sequence[str]], steps: Sequence[Sequence[str]]
                        ) -> list[tuple[int, str, str]]:
    """``(step index, dataset, driver)`` for each DAgger dataset a variant's ``steps`` read that was
    not driven by a policy of the run itself (its driver does not start with ``{run_dir}``)."""
    drivers = {**dagger_drivers(prepare), **dagger_drivers(steps)}
    found = []
    for i, step in enumerate(steps):
        for data in datasets_read(step):
            driver = drivers.get(data)
            if driver is not None and not driver.startswith("{run_dir}"):
                found.append((i, data, driver))
    return found


def foreign_drivers_on_disk(command: Sequence[str], run_dir: Path) -> list[tuple[str, str]]:
    """``(dataset, driver)`` for each dataset folder ``command`` reads whose ``dataset.yaml`` names
    a driver policy outside ``run_dir``: data from outside the grid's steps (e.g. another
    program's DAgger round), checked just before the step runs."""
    found = []
    for data in datasets_read(command):
        try:
            saved = yaml.safe_load((Path(data) / "dataset.yaml").read_text()) or {}
        except (OSError, yaml.YAMLError):
            continue
        driver = str(((saved.get("driver") or {}) if isinstance(saved, dict) else {}).get("policy") or "")
        if driver and not Path(driver).resolve().is_relative_to(Path(run_dir).resolve()):
            found.append((data, driver))
    return found
