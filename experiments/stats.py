"""Statistics over training seeds: bootstrap confidence intervals, the interquartile mean and the
probability of improvement (as rliable defines them: Agarwal et al. 2021), on SciPy.

The unit of a sample is one training seed (its score averaged over the cells' traffic seeds):
runs are what repeat, the traffic seeds of one run are not independent of its training.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy import stats

CONFIDENCE = 0.95
RESAMPLES = 10_000


@dataclass(frozen=True)
class Interval:
    """A statistic of a sample and its bootstrap interval (``low``, ``high``); ``n`` samples.
    With one sample the interval is that sample (no spread is known)."""

    value: float
    low: float
    high: float
    n: int

    def __str__(self) -> str:
        return f"{self.value:.3f} [{self.low:.3f}, {self.high:.3f}]"


def bootstrap_mean(sample: Sequence[float], confidence: float = CONFIDENCE, resamples: int = RESAMPLES,
                   seed: int = 0) -> Interval:
    """The mean and its percentile-bootstrap interval."""
    x = np.asarray(sample, dtype=float)
    if len(x) < 2 or np.all(x == x[0]):
        return Interval(float(x.mean()), float(x.min()), float(x.max()), len(x))
    res = stats.bootstrap((x,), np.mean, confidence_level=confidence, n_resamples=resamples,
                          method="percentile", random_state=np.random.default_rng(seed))
    return Interval(float(x.mean()), float(res.confidence_interval.low), float(res.confidence_interval.high), len(x))


def interquartile_mean(sample: Sequence[float]) -> float:
    """The mean of the middle 50 % (rliable's IQM: 25 % trimmed from each end)."""
    return float(stats.trim_mean(np.asarray(sample, dtype=float), 0.25))


def probability_of_improvement(x: Sequence[float], y: Sequence[float]) -> float:
    """P(X > Y) + P(X = Y) / 2 for one draw of each: the Mann-Whitney U over n·m (rliable's
    probability of improvement of X over Y)."""
    u = stats.mannwhitneyu(np.asarray(x, float), np.asarray(y, float), alternative="two-sided").statistic
    return float(u) / (len(x) * len(y))


def paired_difference(x: Sequence[float], y: Sequence[float], confidence: float = CONFIDENCE,
                      resamples: int = RESAMPLES, seed: int = 0) -> Interval:
    """Mean of ``x - y`` over paired samples (the same cell and seed) and its bootstrap interval:
    an interval that excludes 0 says the difference is real at that confidence."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if x.shape != y.shape:
        raise ValueError(f"paired samples must have one shape, got {x.shape} and {y.shape}")
    return bootstrap_mean(x - y, confidence, resamples, seed)
