"""Encoder weight files: written by pre-training, loaded into a fusion model by modality name."""
from __future__ import annotations

import dataclasses
import os
import tempfile
from pathlib import Path
from typing import Any

import torch
import torch.nn as nn

from policies.safe_files import UnsafeFileError, load_torch_data

FORMAT = "drivesim-encoder-v1"


def save_encoder(encoder: nn.Module, path: str | os.PathLike, extra: dict[str, Any] | None = None) -> Path:
    """Write ``encoder``'s weights with its modality, name and config, atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    blob = {"format": FORMAT, "modality": encoder.modality, "encoder": encoder.name,
            "config": dataclasses.asdict(encoder.cfg), "state_dict": encoder.state_dict(),
            "extra": extra or {}}
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            torch.save(blob, fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def read_encoder_file(path: str | os.PathLike) -> dict[str, Any]:
    """The contents of an encoder file, with a clear error for anything else."""
    try:
        blob = load_torch_data(path)
    except UnsafeFileError:
        raise
    except Exception as e:  # corrupt or not a torch file
        raise ValueError(f"{path}: not a readable encoder weight file ({e})") from e
    if not isinstance(blob, dict) or blob.get("format") != FORMAT:
        raise ValueError(f"{path}: not a {FORMAT} file")
    return blob


def load_encoder_weights(encoder: nn.Module, path: str | os.PathLike) -> dict[str, Any]:
    """Load a file from :func:`save_encoder` into ``encoder``; modality and shapes must match."""
    blob = read_encoder_file(path)
    if blob["modality"] != encoder.modality or blob["encoder"] != encoder.name:
        raise ValueError(f"{path}: holds a {blob['modality']}/{blob['encoder']} encoder, "
                         f"not {encoder.modality}/{encoder.name}")
    try:
        encoder.load_state_dict(blob["state_dict"])
    except RuntimeError as e:  # sizes differ: say so in one line, naming the file
        raise ValueError(f"{path}: weights do not fit this {encoder.name} config: {e}") from e
    return blob
