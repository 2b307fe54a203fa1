"""``algorithm.compile_encoder``: the SAC update's encoder passes through ``torch.compile``.

Inductor turns each encoder's forward and backward into fused C++ loops (batch norm with its
ReLU, the max pools, the element-wise work around the matrix products), so the update reads and
writes less memory and dispatches fewer ops. The maths is the same up to float rounding
(``tests/rl/test_compiled_update.py``). The first update of each shape compiles (inductor caches
the result on disk for the next run; ``drivesim-bench train`` measures the cost and the gain). Acting keeps
the eager modules: at batch 1 a compiled pass was not faster. Inductor needs a C++ compiler and Python's headers;
:func:`compiler_problem` says which is missing, so a config that asks for it is refused before
any env is built.
"""
from __future__ import annotations

import os
import sysconfig
from typing import Callable

import torch


def compiler_problem() -> str | None:
    """Why inductor could not build its CPU kernels here, or None if it can."""
    try:
        from torch._inductor import cpp_builder

        cpp_builder.get_cpp_compiler()
    except Exception as e:  # noqa: BLE001 - inductor raises its own types; any means none is usable
        return f"torch.compile needs a C++ compiler (g++; tools/setup.sh installs one): {str(e).splitlines()[0]}"
    include = sysconfig.get_paths()["include"]
    if not os.path.isfile(os.path.join(include, "Python.h")):
        return f"torch.compile needs Python's headers (python3-dev; tools/setup.sh installs it): no {include}/Python.h"
    return None


def compiled(module: torch.nn.Module) -> Callable[..., torch.Tensor]:
    """``module`` compiled for fixed shapes (one graph per batch size and train/eval mode); it shares
    the module's parameters, so optimisers, Polyak averaging and checkpoints see no difference."""
    return torch.compile(module, dynamic=False)
