"""ModelNet40 from the standard ``modelnet40_ply_hdf5_2048`` HDF5 point-cloud files.

The folder holds ``ply_data_train{0..4}.h5`` / ``ply_data_test{0,1}.h5`` (datasets ``data``
``(n, 2048, 3)`` float32 and ``label`` ``(n, 1)`` uint8), ``train_files.txt`` /
``test_files.txt`` listing them, and ``shape_names.txt`` with the 40 class names.
"""
from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np


def _find_root(root: str | os.PathLike) -> Path:
    root = Path(root)
    for cand in (root, root / "modelnet40_ply_hdf5_2048"):
        if list(cand.glob("ply_data_*.h5")):
            return cand
    raise FileNotFoundError(f"{root}: no ply_data_*.h5 files (expected modelnet40_ply_hdf5_2048)")


def _split_files(base: Path, split: str) -> list[Path]:
    listing = base / f"{split}_files.txt"
    if listing.is_file():
        # the listed paths are relative to an old layout ("data/modelnet40_ply_hdf5_2048/...");
        # only the file name is meaningful here
        names = [Path(line.strip()).name for line in listing.read_text().splitlines() if line.strip()]
        files = [base / n for n in names]
        missing = [str(f) for f in files if not f.is_file()]
        if missing:
            raise FileNotFoundError(f"{listing}: lists missing files {missing}")
        return files

    def order(p: Path) -> int:
        m = re.search(r"(\d+)\.h5$", p.name)
        return int(m.group(1)) if m else 0

    files = sorted(base.glob(f"ply_data_{split}*.h5"), key=order)
    if not files:
        raise FileNotFoundError(f"{base}: no ply_data_{split}*.h5 files")
    return files


def load_modelnet40(root: str | os.PathLike, split: str = "train",
                    num_points: int | None = None) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """Clouds ``(N, P, 3)`` float32, labels ``(N,)`` int64 and class names.

    ``num_points`` keeps the first P of the 2048 stored points (the files store them in a
    random order, so that is a random subset); None keeps all.
    """
    import h5py

    if split not in ("train", "test"):
        raise ValueError(f"split: must be 'train' or 'test', got {split!r}")
    base = _find_root(root)
    clouds, labels = [], []
    for f in _split_files(base, split):
        try:
            with h5py.File(f, "r") as h:
                data = np.asarray(h["data"][:, :num_points, :3], dtype=np.float32)
                lab = np.asarray(h["label"][:], dtype=np.int64).reshape(-1)
        except (OSError, KeyError) as e:
            raise ValueError(f"{f}: not a ModelNet40 HDF5 file ({e})") from e
        if len(lab) != len(data):
            raise ValueError(f"{f}: {len(data)} clouds but {len(lab)} labels")
        clouds.append(data)
        labels.append(lab)
    names_file = base / "shape_names.txt"
    names = tuple(n.strip() for n in names_file.read_text().splitlines() if n.strip()) \
        if names_file.is_file() else tuple(str(i) for i in range(40))
    return np.concatenate(clouds), np.concatenate(labels), names
