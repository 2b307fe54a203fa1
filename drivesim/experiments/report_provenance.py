"""A report's provenance section: the code a grid is pinned to, the code each run's steps ran on,
and the digests of the data and models they read; a run made by other code is flagged."""
from __future__ import annotations

from drivesim.experiments import ledger
from drivesim.experiments.config import GridConfig
from drivesim.experiments.provenance import code_text, read_pin, same_code
from drivesim.experiments.runner import plan, run_state


def run_code_status(entry: dict, pin: dict | None) -> str:
    """``pinned code``, ``other code: ...`` or ``not recorded`` for a ledger entry's steps."""
    codes = entry.get("code")
    if not codes or any(c is None for c in codes):
        return "not recorded (commit at finish only: " + str(entry.get("commit", "?")) + ")"
    changed = [i for i, same in enumerate(entry.get("code_unchanged") or []) if same is False]
    if changed:
        return f"**code changed during step {changed[0]}**"
    others = sorted({code_text(c) for c in codes if pin is None or not same_code(c, pin)})
    if others:
        return "**other code: " + ", ".join(others) + "**"
    return "pinned code"


def _short(path: str, grid: GridConfig, run_dir: str) -> str:
    return path.replace(run_dir, "{run_dir}").replace(str(grid.grid_dir), "{grid_dir}")


def provenance_lines(grid: GridConfig) -> list[str]:
    """The ``## Provenance`` section of a grid's report."""
    pin = read_pin(grid.results_dir)
    lines = ["## Provenance", ""]
    if pin is None:
        lines += ["The grid has no pin: its runs were made before grids recorded the code they started on, and "
                  "each run's commit is HEAD when it finished, with no dirty flag.", ""]
    else:
        tree = "a clean tree" if not pin.get("dirty") else f"a **dirty** tree (diff SHA-256 {pin['diff_sha256']})"
        lines += [f"Pinned to `{code_text(pin)}`, {tree}, when its first run started ({pin.get('started', '?')}).", ""]
    rows, flagged = [], []
    shared: dict[str, dict[str, list[str]]] = {}  # grid-level input -> digest -> runs that read it
    for run in plan(grid):
        if run_state(grid, run) != "done":
            continue
        entry = ledger.entry(grid, run)
        status = run_code_status(entry, pin)
        if status != "pinned code":
            flagged.append(run.label)
        read = {}
        for inputs in entry.get("inputs") or []:
            read.update({_short(p, grid, str(run.run_dir)): d[:10] for p, d in (inputs or {}).items()})
        for p, d in read.items():
            if p.startswith("{grid_dir}"):
                readers = shared.setdefault(p, {}).setdefault(d, [])
                if run.label not in readers:
                    readers.append(run.label)
        rows.append(f"| {run.label} | {status} | " + (", ".join(f"`{p}` {d}" for p, d in read.items()) or "–") + " |")
    if rows:
        verdict = (f"All {len(rows)} finished runs ran on the pinned code." if not flagged else
                   f"{len(rows) - len(flagged)} of {len(rows)} finished runs ran on the pinned code; "
                   f"flagged: {', '.join(flagged)}.")
        lines += [verdict, "", "| run | code its steps ran on | data and models read (SHA-256, first 10) |",
                  "|---|---|---|", *rows, ""]
    for p, digests in shared.items():
        if len(digests) > 1:
            lines += [f"**`{p}` was read with {len(digests)} different digests**: " + "; ".join(
                f"{d} by {', '.join(runs)}" for d, runs in digests.items()) + ".", ""]
    return lines


def prepare_lines(made: list[dict]) -> list[str]:
    """What the ledger shows of the grid's ``prepare`` makings (``made``: oldest first): whether
    every run started from the same shared models and data. Each later making is compared with
    the first here (:func:`~drivesim.experiments.ledger.same_making`), not by its stored verdict,
    which older code set to true when there was nothing to compare."""
    if not made:
        return []
    if len(made) == 1:
        return ["The `prepare` steps were made once (`prepare.json` in the ledger).", ""]
    verdicts = [ledger.same_making(made[0], m.get("files") or {}, m.get("outputs") or {}) for m in made[1:]]
    text = f"The `prepare` steps were made {len(made)} times (a grid resumed on a fresh clone makes them again); "
    if False in verdicts:
        text += ("their models or data were **not** identical each time: runs of different sittings started from "
                 "different data (`prepare.json` in the ledger).")
    elif None in verdicts:
        text += ("the first making recorded no digest of what it made, so the ledger cannot show that runs of "
                 "different sittings started from the same data (the digests each run read are above).")
    else:
        text += "their models and data had the same digests each time, so every run started from the same data."
    return [text, ""]
