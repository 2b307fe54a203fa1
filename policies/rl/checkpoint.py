"""Crash-safe checkpoints: atomic writes, the last few kept, refusal of bad files, fallback.

A checkpoint is one ``torch.save`` file ``model_<iteration>.pt`` in the run's checkpoint
directory. It is written to a temp file in the same directory, fsynced, renamed over the final
name and the directory fsynced, so a crash (even SIGKILL mid-write) leaves either the old set
of checkpoints or the new one, never a half file under a final name. On load, a file that does
not unpickle, lacks fields, or was made for other observation/action spaces is refused with a
:class:`CheckpointError` naming it; :func:`load_latest_good` then falls back to the previous one.
A checkpoint holds tensors and plain data only and is read without running code from it
(:mod:`policies.safe_files`): a file whose pickle would call code is refused before it can.
"""
from __future__ import annotations

import os
import re
import warnings
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping

import torch

from policies.safe_files import UnsafeFileError, load_torch_data, plain_data

FORMAT = "drivesim-sac/1"
REQUIRED = ("format", "algorithm", "iteration", "total_env_steps", "config", "obs_spec", "num_actions", "rng")
_NAME = re.compile(r"^model_(\d+)\.pt$")


class CheckpointError(RuntimeError):
    """A checkpoint file that cannot be used (corrupt, truncated or mismatched)."""


def spec_to_plain(spec: Mapping[str, tuple[tuple[int, ...], torch.dtype]]) -> dict[str, list]:
    return {k: [list(shape), str(dtype).replace("torch.", "")] for k, (shape, dtype) in sorted(spec.items())}


def save_atomic(payload: Mapping[str, Any], path: str | os.PathLike) -> Path:
    """``torch.save`` to a temp file, fsync, rename to ``path``, fsync the directory."""
    path = Path(path)
    payload = plain_data(dict(payload), path.name)  # what is written must load with weights_only
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    try:
        with open(tmp, "wb") as f:
            torch.save(payload, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    fd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
    return path


def list_checkpoints(directory: str | os.PathLike) -> list[Path]:
    """Final-named checkpoints in ``directory``, oldest first (temp files are ignored)."""
    d = Path(directory)
    if not d.is_dir():
        return []
    found = [(int(m.group(1)), p) for p in d.iterdir() if (m := _NAME.match(p.name))]
    return [p for _, p in sorted(found)]


def checkpoint_path(directory: str | os.PathLike, iteration: int) -> Path:
    return Path(directory) / f"model_{iteration:08d}.pt"


def prune(directory: str | os.PathLike, keep: int) -> None:
    """Delete all but the newest ``keep`` checkpoints, and temp files left by a crash."""
    ckpts = list_checkpoints(directory)
    for p in ckpts[:-keep] if keep > 0 else []:
        p.unlink(missing_ok=True)
    remove_stale_temps(directory)


def remove_stale_temps(directory: str | os.PathLike) -> None:
    """Delete temp files of saves whose writer is gone (a kill mid-save)."""
    for p in Path(directory).glob(".*.pt.tmp*"):
        if not _pid_alive(p):
            p.unlink(missing_ok=True)


def _pid_alive(tmp: Path) -> bool:
    try:
        pid = int(tmp.name.rsplit("tmp", 1)[1])
    except (IndexError, ValueError):
        return False
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except OSError:
        return False
    return True


def load(path: str | os.PathLike, obs_spec: Mapping[str, Any] | None = None, num_actions: int | None = None,
         map_location: str | torch.device = "cpu") -> dict[str, Any]:
    """Read and check one checkpoint; :class:`CheckpointError` (naming the file) if unusable."""
    path = Path(path)
    try:
        payload = load_torch_data(path, map_location=map_location)
    except UnsafeFileError as e:
        raise CheckpointError(str(e)) from None
    except Exception as e:  # truncated zip, garbage bytes, missing file ...
        raise CheckpointError(f"{path}: cannot be read as a checkpoint ({type(e).__name__}: {e})") from e
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise CheckpointError(f"{path}: not a {FORMAT} checkpoint")
    missing = [k for k in REQUIRED if k not in payload]
    if missing:
        raise CheckpointError(f"{path}: checkpoint lacks {missing}")
    check_spaces(payload, path, obs_spec, num_actions)
    return payload


def check_spaces(payload: Mapping[str, Any], path: str | os.PathLike, obs_spec: Mapping[str, Any] | None = None,
                 num_actions: int | None = None) -> None:
    """:class:`CheckpointError` (naming ``path``) if the checkpoint was made for other spaces."""
    if obs_spec is not None:
        want = spec_to_plain(obs_spec)
        if payload["obs_spec"] != want:
            raise CheckpointError(f"{path}: made for observations {payload['obs_spec']}, but this env gives {want}")
    if num_actions is not None and payload["num_actions"] != num_actions:
        raise CheckpointError(f"{path}: made for {payload['num_actions']} actions, but this env has {num_actions}")


def first_usable(paths: Iterable[Path], load_one: Callable[[Path], Any],
                 report: Callable[[CheckpointError], None]) -> tuple[Path, Any] | None:
    """``(path, load_one(path))`` for the first path whose load does not raise a
    :class:`CheckpointError`; each refused one goes to ``report``. None if none loads."""
    for path in paths:
        try:
            return path, load_one(path)
        except CheckpointError as e:
            report(e)
    return None


def load_latest_good(directory: str | os.PathLike, obs_spec: Mapping[str, Any] | None = None,
                     num_actions: int | None = None, map_location: str | torch.device = "cpu",
                     refused: list[CheckpointError] | None = None) -> tuple[Path, dict[str, Any]] | None:
    """The newest checkpoint that loads and matches; each refused one is reported as a warning
    and, when ``refused`` is given, appended to it."""
    def report(e: CheckpointError) -> None:
        warnings.warn(f"skipping checkpoint: {e}", RuntimeWarning, stacklevel=5)
        if refused is not None:
            refused.append(e)

    return first_usable(reversed(list_checkpoints(directory)),
                        lambda path: load(path, obs_spec, num_actions, map_location), report)


def load_replay(path: Path, replay: Any, iteration: int) -> bool:
    """Refill ``replay`` from ``path`` when it was written with the checkpoint of ``iteration``;
    a missing, stale or damaged file leaves it empty (with a warning) and never stops a resume."""
    if not path.exists():
        return False
    try:
        saved = load_torch_data(path)
        if int(saved["iteration"]) != iteration:
            warnings.warn(f"{path}: replay of iteration {saved['iteration']}, checkpoint {iteration}: "
                          "starting with an empty replay", RuntimeWarning, stacklevel=2)
            return False
        replay.load_state_dict(saved["replay"])
    except Exception as e:  # a damaged replay must not stop a resume
        warnings.warn(f"{path}: replay not restored ({type(e).__name__}: {e})", RuntimeWarning, stacklevel=2)
        replay.clear()
        return False
    return True


def rng_state() -> dict[str, Any]:
    import random

    import numpy as np

    state = {"python": random.getstate(), "numpy": np.random.get_state(legacy=False), "torch": torch.get_rng_state()}
    if torch.cuda.is_available() and torch.cuda.is_initialized():
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def set_rng_state(state: Mapping[str, Any]) -> None:
    import random

    import numpy as np

    random.setstate(state["python"])
    numpy_state = state["numpy"]
    if isinstance(numpy_state, Mapping):  # saved as plain data: the key array came back as a tensor
        numpy_state = {**numpy_state, "state": {**numpy_state["state"],
                                                "key": np.asarray(numpy_state["state"]["key"], dtype=np.uint32)}}
    np.random.set_state(numpy_state)
    torch.set_rng_state(state["torch"].cpu())
    if "cuda" in state and torch.cuda.is_available():
        torch.cuda.set_rng_state_all([s.cpu() for s in state["cuda"]])
