"""Two torch threads (CI has two cores) and a fixed seed for every test."""
from __future__ import annotations

import os

# Spinning OpenMP workers waste the shared cores of a small VM (measured here: a 2-thread
# matmul 3-5x slower than 1 thread with the default spin-wait, on par with PASSIVE). This only
# takes effect when torch has not been imported yet; an explicit setting wins.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import pytest  # noqa: E402
import torch  # noqa: E402

torch.set_num_threads(2)


@pytest.fixture(autouse=True)
def _seed() -> None:
    torch.manual_seed(0)
