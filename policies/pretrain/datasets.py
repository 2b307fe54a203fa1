"""Named pre-training datasets -> in-memory train / test splits."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from policies.pretrain.cifar import load_cifar100
from policies.pretrain.modelnet import load_modelnet40
from policies.pretrain.synthetic import synthetic_depth, synthetic_points, synthetic_rgb

#: which modalities each dataset can train
DATASET_MODALITIES = {"synthetic": ("rgb", "depth", "lidar"), "cifar100": ("rgb",), "modelnet40": ("lidar",)}


@dataclass
class Split:
    """Inputs (in an encoder's raw layout), int64 labels and class names."""

    inputs: torch.Tensor
    labels: torch.Tensor
    class_names: tuple[str, ...]

    def __post_init__(self) -> None:
        if len(self.inputs) != len(self.labels):
            raise ValueError(f"{len(self.inputs)} inputs but {len(self.labels)} labels")

    def __len__(self) -> int:
        return len(self.labels)

    @property
    def num_classes(self) -> int:
        return len(self.class_names)


def _split(x: np.ndarray, y: np.ndarray, names: tuple[str, ...]) -> Split:
    return Split(torch.from_numpy(np.ascontiguousarray(x)), torch.from_numpy(y), names)


def load_dataset(name: str, modality: str, root: str | None = None, *, image_size: int = 32,
                 num_points: int = 1024, num_train: int = 1000, num_test: int = 500,
                 seed: int = 0) -> tuple[Split, Split]:
    """``(train, test)`` for dataset ``name`` feeding the ``modality`` encoder.

    ``synthetic`` needs no files (``image_size`` / ``num_points`` / ``num_train`` /
    ``num_test`` / ``seed`` shape it); ``cifar100`` and ``modelnet40`` read the local ``root``.
    """
    if name not in DATASET_MODALITIES:
        raise ValueError(f"dataset: unknown {name!r}; known: {sorted(DATASET_MODALITIES)}")
    if modality not in DATASET_MODALITIES[name]:
        raise ValueError(f"dataset: {name!r} has no {modality!r} data (it has {DATASET_MODALITIES[name]})")
    if name == "synthetic":
        gen = {"rgb": lambda n, s: synthetic_rgb(n, image_size, s),
               "depth": lambda n, s: synthetic_depth(n, image_size, s),
               "lidar": lambda n, s: synthetic_points(n, num_points, s)}[modality]
        # different seeds for the two splits: the test set holds unseen samples
        return _split(*gen(num_train, seed)), _split(*gen(num_test, seed + 1_000_003))
    if root is None:
        raise ValueError(f"data: dataset {name!r} needs a local path (nothing is downloaded)")
    if name == "cifar100":
        return _split(*load_cifar100(root, "train")), _split(*load_cifar100(root, "test"))
    return (_split(*load_modelnet40(root, "train", num_points)),
            _split(*load_modelnet40(root, "test", num_points)))
