"""Noise bursts injected into the expert's actions while a dataset is recorded (CIL's recipe,
Codevilla et al. 2018): the car drifts off the expert's line for a moment and the recorded
label, the expert's *clean* action, shows how to recover."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scenes.configtools import require


@dataclass
class NoiseConfig:
    """A burst starts with ``probability`` per step (when none is running), lasts a uniform
    ``duration_steps`` range, and adds a triangular pulse (up, then down) of a random sign and a
    peak up to ``steer`` / ``pedal`` (action units) to the expert's action."""

    probability: float = 0.02
    duration_steps: tuple[int, int] = (10, 30)
    steer: float = 0.35
    pedal: float = 0.3

    def validate(self, prefix: str = "noise") -> None:
        require(0.0 <= self.probability <= 1.0, f"{prefix}.probability", f"must be in [0, 1], got {self.probability}")
        lo, hi = self.duration_steps
        require(1 <= lo <= hi, f"{prefix}.duration_steps", f"must be 1 <= min <= max, got {self.duration_steps}")
        for name in ("steer", "pedal"):
            value = getattr(self, name)
            require(0.0 <= value <= 2.0, f"{prefix}.{name}", f"must be in [0, 2], got {value}")


class BurstNoise:
    """Per-step noise (2,) for one episode, drawn from its own generator (so an episode's noise
    depends on its seed only)."""

    def __init__(self, cfg: NoiseConfig, seed: int):
        self.cfg = cfg
        self.rng = np.random.default_rng(seed)
        self._profile = np.zeros((0, 2))

    def __call__(self) -> tuple[np.ndarray, bool]:
        """``(noise (2,), in_burst)`` for the next step."""
        if len(self._profile) == 0 and self.cfg.probability > 0 and self.rng.random() < self.cfg.probability:
            lo, hi = self.cfg.duration_steps
            n = int(self.rng.integers(lo, hi + 1))
            ramp = 1.0 - np.abs(np.linspace(-1.0, 1.0, n + 2)[1:-1])  # triangular, never 0 inside
            peak = self.rng.uniform(0.3, 1.0, 2) * np.array([self.cfg.steer, self.cfg.pedal])
            peak *= self.rng.choice([-1.0, 1.0], 2)
            self._profile = ramp[:, None] * peak[None]
        if len(self._profile) == 0:
            return np.zeros(2), False
        step, self._profile = self._profile[0], self._profile[1:]
        return step, True
