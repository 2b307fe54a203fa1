"""Reading the files people share (checkpoints, replay buffers, weights) without running code.

``torch.load`` unpickles, and a pickle can call any importable function while it loads. Every
torch file drivesim reads goes through :func:`load_torch_data`: ``weights_only=True`` (tensors,
containers, numbers, strings), plus numpy arrays and scalars, whose reconstruction only copies
bytes into a fresh array (the same allowance Hugging Face accelerate makes). A file whose pickle
names any other callable is refused with :class:`UnsafeFileError`, naming the file and the
callables, and nothing in it has run. :func:`plain_data` is the saving side: it turns numpy
values into tensors and numbers and rejects anything else, so what drivesim writes always loads.
"""
from __future__ import annotations

import os
import pickle
from collections import OrderedDict
from typing import IO, Any

import numpy as np
import torch

_RECONSTRUCT = np._core.multiarray._reconstruct
_SCALAR = np._core.multiarray.scalar
_DTYPES = (np.bool_, np.uint8, np.uint32, np.int32, np.int64, np.float16, np.float32, np.float64)
# numpy 1.x pickles name numpy.core, numpy 2.x numpy._core: allow both spellings of the two functions
NUMPY_GLOBALS: list[Any] = [
    _RECONSTRUCT, (_RECONSTRUCT, "numpy.core.multiarray._reconstruct"),
    _SCALAR, (_SCALAR, "numpy.core.multiarray.scalar"),
    np.ndarray, np.dtype, *(type(np.dtype(t)) for t in _DTYPES),
]


class UnsafeFileError(ValueError):
    """A file whose pickle would call code beyond plain data to load (names the file)."""


def load_torch_data(path: str | os.PathLike, map_location: str | torch.device | None = "cpu") -> Any:
    """``torch.load`` that can only build data; :class:`UnsafeFileError` for anything else.

    Other failures (missing, truncated, not a torch file) propagate as torch raises them."""
    try:
        with torch.serialization.safe_globals(NUMPY_GLOBALS):
            return torch.load(path, map_location=map_location, weights_only=True)
    except pickle.UnpicklingError as e:
        if "weights only load failed" not in str(e).lower():
            raise
        try:  # reads the pickle's opcodes only, runs nothing
            names = torch.serialization.get_unsafe_globals_in_checkpoint(path)
        except Exception:
            names = []
        what = ", ".join(n for n in names if not n.startswith("numpy.")) or "objects other than tensors and data"
        raise UnsafeFileError(f"{path}: refused: loading it would call {what}, which can run code; "
                              "drivesim files hold only tensors and plain data") from None


class _NumpyOnlyUnpickler(pickle.Unpickler):
    """An unpickler for plain pickles (CIFAR) that can build numpy arrays and nothing else."""

    _ALLOWED = {("numpy.core.multiarray", "_reconstruct"), ("numpy._core.multiarray", "_reconstruct"),
                ("numpy.core.multiarray", "scalar"), ("numpy._core.multiarray", "scalar"),
                ("numpy", "ndarray"), ("numpy", "dtype")}

    def find_class(self, module: str, name: str) -> Any:
        if (module, name) == ("_codecs", "encode"):  # how Python 3 writes bytes at protocol 2
            return _latin1_bytes
        if (module, name) not in self._ALLOWED:
            raise UnsafeFileError(f"refused: the pickle would call {module}.{name}, which can run code")
        return super().find_class(module, name)


def _latin1_bytes(text: str, encoding: str = "utf-8") -> bytes:
    if encoding != "latin1" or not isinstance(text, str):
        raise UnsafeFileError(f"refused: the pickle would call _codecs.encode with {encoding!r}")
    return text.encode("latin1")


def load_numpy_pickle(fh: IO[bytes], encoding: str = "bytes") -> Any:
    """``pickle.load`` limited to containers, numbers, strings and numpy arrays."""
    return _NumpyOnlyUnpickler(fh, encoding=encoding).load()


def plain_data(obj: Any, where: str = "payload") -> Any:
    """``obj`` with numpy arrays as tensors and numpy scalars as numbers; a ``TypeError``
    naming the dotted place of anything :func:`load_torch_data` would not read back."""
    if obj is None or isinstance(obj, (bool, int, float, str, bytes, torch.Tensor, torch.Size, torch.dtype)):
        return obj
    if isinstance(obj, np.ndarray):
        return torch.from_numpy(np.ascontiguousarray(obj))
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, (dict, OrderedDict)):
        out = {k: plain_data(v, f"{where}.{k}") for k, v in obj.items()}
        return OrderedDict(out) if isinstance(obj, OrderedDict) else out
    if isinstance(obj, (list, tuple)):
        items = [plain_data(v, f"{where}[{i}]") for i, v in enumerate(obj)]
        return items if isinstance(obj, list) else tuple(items)
    raise TypeError(f"{where}: {type(obj).__name__} is not plain data (tensors, numbers, strings, containers)")
