"""CIFAR-100 from its standard python-pickle files (``cifar-100-python/{train,test,meta}``), read
with an unpickler that can build numpy arrays and nothing else."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from policies.safe_files import load_numpy_pickle


def _find_root(root: str | os.PathLike) -> Path:
    root = Path(root)
    for cand in (root, root / "cifar-100-python"):
        if (cand / "train").is_file() or (cand / "test").is_file():
            return cand
    raise FileNotFoundError(f"{root}: no CIFAR-100 'train'/'test' pickle files here "
                            f"(expected the extracted cifar-100-python folder)")


def _unpickle(path: Path) -> dict:
    try:
        with path.open("rb") as fh:
            return load_numpy_pickle(fh)
    except Exception as e:
        raise ValueError(f"{path}: not a CIFAR-100 pickle file ({e})") from e


def _get(d: dict, key: str):
    """CIFAR pickles use bytes keys; accept str keys too."""
    if key.encode() in d:
        return d[key.encode()]
    if key in d:
        return d[key]
    raise KeyError(key)


def load_cifar100(root: str | os.PathLike, split: str = "train",
                  label: str = "fine") -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """Images ``(N, 32, 32, 3)`` uint8, labels ``(N,)`` int64 and class names.

    ``label``: "fine" (100 classes) or "coarse" (20 superclasses). Each row of ``data`` holds
    the 1024 red, then 1024 green, then 1024 blue values of a 32x32 image in row-major order.
    """
    if split not in ("train", "test"):
        raise ValueError(f"split: must be 'train' or 'test', got {split!r}")
    if label not in ("fine", "coarse"):
        raise ValueError(f"label: must be 'fine' or 'coarse', got {label!r}")
    base = _find_root(root)
    d = _unpickle(base / split)
    try:
        data = np.asarray(_get(d, "data"), dtype=np.uint8)
        labels = np.asarray(_get(d, f"{label}_labels"), dtype=np.int64)
    except KeyError as e:
        raise ValueError(f"{base / split}: missing key {e} of a CIFAR-100 batch") from e
    if data.ndim != 2 or data.shape[1] != 3072 or len(labels) != len(data):
        raise ValueError(f"{base / split}: data {data.shape} / labels {labels.shape} are not CIFAR-100 shaped")
    images = data.reshape(-1, 3, 32, 32).transpose(0, 2, 3, 1).copy()
    n_classes = 100 if label == "fine" else 20
    names: tuple[str, ...] = tuple(str(i) for i in range(n_classes))
    if (base / "meta").is_file():
        meta = _unpickle(base / "meta")
        try:
            names = tuple(n.decode() if isinstance(n, bytes) else str(n)
                          for n in _get(meta, f"{label}_label_names"))
        except KeyError:
            pass
    return images, labels, names
