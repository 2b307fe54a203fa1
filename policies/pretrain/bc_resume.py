"""A BC run's resume point: everything the loop needs to go on mid-epoch as if never stopped.

``<out>/resume.pt`` holds the model, the optimiser and the learning-rate schedule, every random
state (Python, NumPy, torch's global one that draws the augmentation, and the generator that
draws each epoch's frame order), the epoch's frame order and the position in it, the running
sums of the epoch's losses and the rows logged so far. It is written atomically (a temp file,
fsync, rename: a kill mid-write leaves the previous one), read with ``weights_only``, and refused
when it was made with another config or other training episodes, naming what differs.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import torch

from policies.rl import checkpoint as ckpt
from policies.safe_files import UnsafeFileError, load_torch_data

RESUME_FILE = "resume.pt"
FORMAT = "drivesim-bc-resume-1"


class BCResumeError(ValueError):
    """A resume point that cannot be used (missing, unreadable, or of another run)."""


@dataclass
class Progress:
    """Where the loop is: the next batch is ``order[position:position + batch_size]`` of ``epoch``
    (``order`` None: the epoch has not drawn its order yet)."""

    epoch: int = 1
    position: int = 0
    order: torch.Tensor | None = None
    sums: dict[str, float] = field(default_factory=dict)
    batches: int = 0
    updates: int = 0
    rows: list[dict[str, Any]] = field(default_factory=list)
    seconds: float = 0.0


def fingerprint(config: Mapping[str, Any], train_episodes: Sequence[str | Path]) -> dict[str, Any]:
    """What a resume point must have been made with: the BC config (its budget, optimiser,
    model) and the training episodes, in order."""
    return {"config": dict(config), "train_episodes": [str(p) for p in train_episodes]}


def path(out: Path) -> Path:
    return Path(out) / RESUME_FILE


def save(out: Path, model: torch.nn.Module, opt: torch.optim.Optimizer, sched: Any, gen: torch.Generator,
         progress: Progress, made_with: Mapping[str, Any]) -> Path:
    """Write the resume point atomically; returns its path."""
    payload = {"format": FORMAT, "model": model.state_dict(), "optimizer": opt.state_dict(),
               "scheduler": sched.state_dict(), "generator": gen.get_state(), "rng": ckpt.rng_state(),
               "progress": {**progress.__dict__}, "made_with": dict(made_with)}
    return ckpt.save_atomic(payload, path(out))


def _first_difference(saved: Any, now: Any, key: str) -> str | None:
    if isinstance(saved, Mapping) and isinstance(now, Mapping):
        for k in sorted(set(saved) | set(now), key=str):
            found = _first_difference(saved.get(k), now.get(k), f"{key}.{k}" if key else str(k))
            if found:
                return found
        return None
    return None if saved == now else f"{key} ({saved!r} != {now!r})"


def restore(payload: Mapping[str, Any], model: torch.nn.Module, opt: torch.optim.Optimizer, sched: Any,
            gen: torch.Generator) -> Progress:
    """Put a resume point (:func:`read`) back into the given objects and the random states;
    returns the :class:`Progress` to go on from."""
    model.load_state_dict(payload["model"])
    opt.load_state_dict(payload["optimizer"])
    sched.load_state_dict(payload["scheduler"])
    gen.set_state(payload["generator"])
    ckpt.set_rng_state(payload["rng"])
    return Progress(**payload["progress"])


def read(out: Path, made_with: Mapping[str, Any], required: bool) -> dict | None:
    """The resume point of ``out`` made with ``made_with`` (None where there is none, unless
    ``required``); :class:`BCResumeError` when it is of another run, unreadable or refused."""
    p = path(out)
    if Path(out).is_dir():
        ckpt.remove_stale_temps(out)  # a kill mid-save left its temp file
    if not p.is_file():
        if required:
            raise BCResumeError(f"{out}: no resume point ({RESUME_FILE}); use --resume-or-start to start a fresh run")
        return None
    try:
        payload = load_torch_data(p)
    except UnsafeFileError as e:
        raise BCResumeError(str(e)) from None
    except Exception as e:
        raise BCResumeError(f"{p}: cannot be read ({type(e).__name__}: {e})") from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise BCResumeError(f"{p}: not a {FORMAT} file")
    differs = _first_difference(payload.get("made_with"), dict(made_with), "")
    if differs:
        raise BCResumeError(f"{p}: made with another config or other episodes: {differs}; resume with the same "
                            "items and data, or start in a new --out")
    return payload
