"""Episode shards on disk: one HDF5 file per episode, written whole and renamed into place.

HDF5 (h5py) because it is already the package's and ManiSkill's trajectory format (h5py is a
declared dependency, no new codec library), gives chunked, gzip-compressed datasets readable by
slice without loading an episode, and one file per episode makes an interrupted collection
trivially safe: a file either exists complete under its final name or not at all.

Layout of ``<name>.h5``: ``obs/<group>`` (T, ...) per sensor group, ``action`` (T, 2) the
expert's clean action (the label), ``applied_action`` (T, 2) what was executed (expert or DAgger
driver, plus noise), ``noisy`` (T,) bool, ``expert_driven`` (T,) bool, ``reward`` (T,), ``labels/<name>`` (T,), and the episode's metadata as
attributes (task, town, start, seed, steps, route_completion, ...). Reading an expert episode
adds the labels :mod:`drivesim.dataset.path_labels` derives from its recorded state.
"""
from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any, Mapping, Sequence

import h5py
import numpy as np

from drivesim.dataset.path_labels import PATH_LABELS, derivable, path_labels

SUFFIX = ".h5"
FORMAT = "drivesim-episode-1"
CHUNK_STEPS = 32  # frames per chunk: one chunk per read of a short window, good gzip ratios
#: metadata of the making, not of the data (wall time): left out of :func:`episode_digest`
MAKING_META = ("collection_seconds",)


class ShardError(ValueError):
    """A file that is not a complete drivesim episode shard."""


def _write_group(group: h5py.Group, arrays: Mapping[str, np.ndarray], compression: str | None) -> None:
    for name, value in arrays.items():
        value = np.ascontiguousarray(value)
        chunks = (min(CHUNK_STEPS, len(value)), *value.shape[1:]) if value.ndim and len(value) else None
        group.create_dataset(name, data=value, chunks=chunks, compression=compression if chunks else None,
                             shuffle=bool(chunks and compression))


def write_episode(path: str | os.PathLike, obs: Mapping[str, np.ndarray], arrays: Mapping[str, np.ndarray],
                  labels: Mapping[str, np.ndarray], meta: Mapping[str, Any], compression: str | None = "gzip") -> Path:
    """Write one episode to ``path`` atomically (a ``.tmp`` file renamed into place; a failed
    write, a full disk say, removes its temp file and leaves no shard under the final name)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    try:
        with h5py.File(tmp, "w") as f:
            f.attrs["format"] = FORMAT
            f.attrs["meta"] = json.dumps(dict(meta), sort_keys=True)
            _write_group(f.create_group("obs"), obs, compression)
            _write_group(f, arrays, compression)
            _write_group(f.create_group("labels"), labels, compression)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    os.replace(tmp, path)
    return path


def read_meta(path: str | os.PathLike) -> dict[str, Any]:
    """The metadata of an episode shard; :class:`ShardError` names a file that is not one."""
    try:
        with h5py.File(path, "r") as f:
            if f.attrs.get("format") != FORMAT:
                raise ShardError(f"{path}: not a drivesim episode shard (format {f.attrs.get('format')!r})")
            return json.loads(f.attrs["meta"])
    except (OSError, KeyError, json.JSONDecodeError) as e:
        raise ShardError(f"{path}: not a readable drivesim episode shard ({type(e).__name__}: {e})") from None


def label_names(path: str | os.PathLike) -> list[str]:
    """The per-step labels an episode shard records (read without decoding them)."""
    meta = read_meta(path)  # a file that is no shard is named by its error
    with h5py.File(path, "r") as f:
        derived = list(PATH_LABELS) if derivable(meta) and "state" in f["obs"] else []
        return list(f["labels"]) + derived


def read_episode(path: str | os.PathLike, obs_groups: Sequence[str] | None = None) -> dict[str, Any]:
    """A whole episode: ``{"obs": {...}, "labels": {...}, "action": ..., ..., "meta": {...}}``;
    ``obs_groups`` decodes only those sensor groups (None: all)."""
    meta = read_meta(path)
    with h5py.File(path, "r") as f:
        groups = list(f["obs"]) if obs_groups is None else [k for k in obs_groups if k in f["obs"]]
        out: dict[str, Any] = {"meta": meta, "obs": {k: f["obs"][k][()] for k in groups},
                               "labels": {k: f["labels"][k][()] for k in f["labels"]}}
        for k in f:
            if k not in ("obs", "labels"):
                out[k] = f[k][()]
        if derivable(meta) and "state" in f["obs"]:
            state = out["obs"]["state"] if "state" in out["obs"] else f["obs"]["state"][()]
            out["labels"].update(path_labels(state, meta))
    return out


def select_state(episode: dict[str, Any], layout: Sequence[str], path: str | os.PathLike) -> None:
    """Keep the columns of ``episode``'s state that ``layout`` names, in its order (in place), so
    that a model with fewer state entries (``sensors.state.ego``) trains on episodes recorded
    with more; an entry the episode does not hold is a :class:`ShardError` naming the file."""
    stored = list(episode["meta"].get("state_layout", []))
    if stored == list(layout):
        return
    if not stored:  # recorded without names: usable only as it is
        width = episode["obs"]["state"].shape[-1]
        if width != len(layout):
            raise ShardError(f"{path}: its state names no entries and has {width}, not the {len(layout)} wanted")
        return
    missing = [name for name in layout if name not in stored]
    if missing:
        raise ShardError(f"{path}: its state has no {missing[0]!r} (it holds {', '.join(stored) or 'nothing'})")
    columns = [stored.index(name) for name in layout]
    episode["obs"]["state"] = episode["obs"]["state"][:, columns]
    episode["meta"]["state_layout"] = list(layout)


def episode_digest(path: str | os.PathLike) -> str:
    """SHA-256 of an episode's content: its metadata but :data:`MAKING_META`, and every dataset's
    name, dtype, shape and bytes. The same frames made again, on another clone or day, give the
    same digest; the file's own bytes do not (each file records its collection's wall time)."""
    meta = read_meta(path)
    for key in MAKING_META:
        meta.pop(key, None)
    h = hashlib.sha256(json.dumps(meta, sort_keys=True).encode())
    with h5py.File(path, "r") as f:
        names: list[str] = []
        f.visititems(lambda name, obj: names.append(name) if isinstance(obj, h5py.Dataset) else None)
        for name in sorted(names):
            value = np.ascontiguousarray(f[name][()])
            h.update(f"\0{name}\0{value.dtype.str}\0{value.shape}\0".encode())
            h.update(value.tobytes())
    return h.hexdigest()


def list_episodes(root: str | os.PathLike) -> list[Path]:
    """The complete episode shards under ``root`` (leftover ``.tmp`` files are not episodes)."""
    return sorted(Path(root).glob(f"episodes/*{SUFFIX}"))


def remove_partial(root: str | os.PathLike) -> int:
    """Delete the ``.tmp`` files an interrupted collection left behind; returns how many."""
    stale = list(Path(root).glob(f"episodes/*{SUFFIX}.tmp"))
    for p in stale:
        p.unlink(missing_ok=True)
    return len(stale)
