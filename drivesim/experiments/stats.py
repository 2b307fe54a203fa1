"""Statistics over training seeds × evaluation cells, in words that say only what they can.

The unit is one training seed's score on one cell (its traffic seeds averaged): a grid gives a
matrix of them, seeds in rows and cells in columns. Two bootstraps resample it:

- **stratified** (rliable's ``StratifiedBootstrap``, Agarwal et al. 2021): within each cell the
  seeds are drawn with replacement, each cell on its own; the cells are the benchmark, fixed;
- **crossed**: the seeds are drawn once for all cells and the cells are drawn too, so a seed
  that is good everywhere counts once and the claim must hold over routes like these, not only
  these routes.

A paired comparison of two variants takes the difference on each (seed, cell), tests it with an
exact sign-flip permutation test and a sign test over seeds (the independent units), and, for
reading only, a sign test over the seed × cell pairs (they are not independent: a seed's cells
move together). Below :data:`MIN_SEEDS` no interval is printed: with 3 seeds a 95 % percentile
bootstrap is the seeds' range (the all-one-seed resample has probability 1/27 > 2.5 %), so the
text says "k of n seeds" instead, and no difference is called significant.

rliable itself is not a dependency: its bootstrap is arch's plus seaborn and absl for plotting,
and the stratified resampling is the few lines below (tested against hand computations).
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy import stats

CONFIDENCE = 0.95
RESAMPLES = 10_000
MIN_SEEDS = 5  # training seeds a headline comparison needs before it is tested
MIN_TRAFFIC_SEEDS = 3  # traffic seeds (episodes) per cell it needs
NEGLIGIBLE = 0.01  # a difference smaller than this is not worth a claim, whatever its interval
#: the exact seed-level permutation p a significant difference needs beside its intervals: at 5
#: seeds the two-sided floor is 2/32 = 0.0625, so there it means every seed agrees
PERMUTATION_LEVEL = 0.1
EXACT_FLIPS = 16  # up to this many seeds the permutation test enumerates every sign flip


def _matrix(x: Sequence[Sequence[float]] | np.ndarray) -> np.ndarray:
    m = np.asarray(x, dtype=float)
    if m.ndim == 1:
        m = m[:, None]
    if m.ndim != 2 or m.size == 0 or np.isnan(m).any():
        raise ValueError(f"scores must be a full seeds × cells matrix, got shape {m.shape}"
                         + (" with missing values" if m.size and np.isnan(m).any() else ""))
    return m


def _weighted_mean(x: np.ndarray, w: np.ndarray | None) -> np.ndarray:
    """Mean over the last two axes, weighted by ``w`` (e.g. each cell's steps) when given."""
    if w is None:
        return x.mean(axis=(-2, -1))
    return (x * w).sum(axis=(-2, -1)) / np.maximum(w.sum(axis=(-2, -1)), 1e-12)


def interquartile_mean(sample: Sequence[float] | np.ndarray, axis: int | None = None) -> float | np.ndarray:
    """The mean of the middle 50 % (rliable's IQM: 25 % trimmed from each end)."""
    x = np.asarray(sample, dtype=float)
    if axis is None:
        return float(stats.trim_mean(x.reshape(-1), 0.25))
    return stats.trim_mean(x, 0.25, axis=axis)


def resample(n_seeds: int, n_cells: int, scheme: str, resamples: int, rng: np.random.Generator
             ) -> tuple[np.ndarray, np.ndarray]:
    """Row and column indices, each (resamples, n_seeds, n_cells), of ``scheme``'s resampled matrices."""
    if scheme == "stratified":
        rows = rng.integers(0, n_seeds, size=(resamples, n_seeds, n_cells))
        cols = np.broadcast_to(np.arange(n_cells), rows.shape)
    elif scheme == "crossed":
        seeds = rng.integers(0, n_seeds, size=(resamples, n_seeds))
        cells = rng.integers(0, n_cells, size=(resamples, n_cells))
        rows = np.broadcast_to(seeds[:, :, None], (resamples, n_seeds, n_cells))
        cols = np.broadcast_to(cells[:, None, :], (resamples, n_seeds, n_cells))
    else:
        raise ValueError(f"scheme: must be 'stratified' or 'crossed', got {scheme!r}")
    return rows, cols


def bootstrap_interval(scores: np.ndarray, scheme: str, weights: np.ndarray | None = None,
                       reference: np.ndarray | None = None, reference_weights: np.ndarray | None = None,
                       statistic: str = "mean", confidence: float = CONFIDENCE, resamples: int = RESAMPLES,
                       seed: int = 0) -> tuple[float, float]:
    """Percentile interval of the (weighted) mean or IQM of ``scores`` (seeds × cells) under
    ``scheme``; with ``reference`` (the same shape, paired by seed and cell), of the difference
    ``scores - reference``, both resampled with the same indices."""
    x = _matrix(scores)
    rows, cols = resample(*x.shape, scheme, resamples, np.random.default_rng(seed))

    def value(m: np.ndarray, w: np.ndarray | None) -> np.ndarray:
        r = m[rows, cols]
        if statistic == "iqm":
            return interquartile_mean(r.reshape(resamples, -1), axis=1)
        return _weighted_mean(r, None if w is None else np.asarray(w, float)[rows, cols])

    draws = value(x, weights)
    if reference is not None:
        draws = draws - value(_matrix(reference), reference_weights)
    tail = (1 - confidence) / 2
    low, high = np.quantile(draws, [tail, 1 - tail])
    return float(low), float(high)


def sign_test(differences: Sequence[float] | np.ndarray) -> tuple[int, int, float]:
    """(higher, lower, two-sided exact p) of the signs of ``differences``, ties dropped."""
    d = np.asarray(differences, float).reshape(-1)
    up, down = int((d > 0).sum()), int((d < 0).sum())
    n = up + down
    if n == 0:
        return 0, 0, 1.0
    return up, down, float(min(1.0, 2 * stats.binom.cdf(min(up, down), n, 0.5)))


def permutation_test(differences: Sequence[float] | np.ndarray, resamples: int = RESAMPLES, seed: int = 0) -> float:
    """Two-sided p of a paired sign-flip permutation test of the mean difference: exact (every
    one of the 2^n flips) up to :data:`EXACT_FLIPS` values, else ``resamples`` random flips."""
    d = np.asarray(differences, float).reshape(-1)
    observed = abs(d.mean())
    if len(d) <= EXACT_FLIPS:
        flips = np.array(list(itertools.product((1.0, -1.0), repeat=len(d))))
    else:
        flips = np.random.default_rng(seed).choice((1.0, -1.0), size=(resamples, len(d)))
    means = np.abs(flips @ d) / len(d)
    return float(np.mean(means >= observed - 1e-12))


def min_permutation_p(n: int) -> float:
    """The smallest two-sided p an exact sign-flip test over ``n`` seeds can give (2 / 2^n)."""
    return min(1.0, 2.0 / 2 ** n) if n else 1.0


def seeds_text(n: int) -> str:
    return f"{n} seed" + ("" if n == 1 else "s")


@dataclass(frozen=True)
class Summary:
    """A variant's score over ``n_seeds`` × ``n_cells``: the (weighted) mean, the IQM, each seed's
    mean and, at :data:`MIN_SEEDS` seeds or more, the stratified and crossed intervals."""

    mean: float
    iqm: float
    seed_means: tuple[float, ...]
    n_cells: int
    stratified: tuple[float, float] | None = None
    crossed: tuple[float, float] | None = None

    @property
    def n_seeds(self) -> int:
        return len(self.seed_means)

    def text(self) -> str:
        """``0.412 [0.35, 0.46]`` with an interval; ``0.412 (3 seeds: 0.30–0.50)`` below
        :data:`MIN_SEEDS`; ``0.412 (1 seed)``."""
        if self.stratified is not None:
            return f"{self.mean:.3f} [{self.stratified[0]:.3f}, {self.stratified[1]:.3f}]"
        if self.n_seeds == 1:
            return f"{self.mean:.3f} (1 seed)"
        return f"{self.mean:.3f} ({self.n_seeds} seeds: {min(self.seed_means):.3f}–{max(self.seed_means):.3f})"


def summarise(scores: np.ndarray, weights: np.ndarray | None = None, resamples: int = RESAMPLES,
              seed: int = 0) -> Summary:
    """:class:`Summary` of a seeds × cells matrix (``weights``: each entry's weight, e.g. its steps)."""
    x = _matrix(scores)
    w = None if weights is None else _matrix(weights)
    seed_means = tuple(float(v) for v in (x.mean(1) if w is None else (x * w).sum(1) / np.maximum(w.sum(1), 1e-12)))
    intervals = {}
    if x.shape[0] >= MIN_SEEDS:
        intervals = {s: bootstrap_interval(x, s, w, resamples=resamples, seed=seed) for s in ("stratified", "crossed")}
    return Summary(float(_weighted_mean(x, w)), interquartile_mean(x), seed_means, x.shape[1], **intervals)


@dataclass(frozen=True)
class Comparison:
    """``scores - reference`` paired by seed and cell: the mean difference, per-seed signs and
    tests, the seed × cell pairs' signs, and (at :data:`MIN_SEEDS` seeds) both intervals."""

    difference: float
    seed_differences: tuple[float, ...]
    permutation_p: float
    sign_p: float
    pairs_higher: int
    pairs_lower: int
    pairs_sign_p: float
    stratified: tuple[float, float] | None
    crossed: tuple[float, float] | None
    traffic_seeds: int

    @property
    def n_seeds(self) -> int:
        return len(self.seed_differences)

    @property
    def seeds_higher(self) -> int:
        return sum(d > 0 for d in self.seed_differences)

    @property
    def seeds_lower(self) -> int:
        return sum(d < 0 for d in self.seed_differences)

    def seeds_words(self) -> str:
        """``4 of 5 seeds higher`` (or lower, whichever the mean difference says; ``1 lower`` added)."""
        n, up, down = self.n_seeds, self.seeds_higher, self.seeds_lower
        if self.difference >= 0:
            return f"{up} of {n} seeds higher" + (f", {down} lower" if down else "")
        return f"{down} of {n} seeds lower" + (f", {up} higher" if up else "")

    def interval_text(self) -> str:
        if self.stratified is None or self.crossed is None:
            return "–"
        return (f"[{self.stratified[0]:+.3f}, {self.stratified[1]:+.3f}] / "
                f"[{self.crossed[0]:+.3f}, {self.crossed[1]:+.3f}]")

    def verdict(self) -> str:
        """``significant`` only with enough samples, both intervals excluding 0 by at least
        :data:`NEGLIGIBLE` and the seeds' permutation p under :data:`PERMUTATION_LEVEL`; else why not."""
        if self.n_seeds < MIN_SEEDS or self.traffic_seeds < MIN_TRAFFIC_SEEDS:
            return (f"not tested ({seeds_text(self.n_seeds)}, {self.traffic_seeds} traffic seed(s) per cell; "
                    f"needs {MIN_SEEDS} and {MIN_TRAFFIC_SEEDS})")
        assert self.stratified is not None and self.crossed is not None
        excludes = all(lo > 0 or hi < 0 for lo, hi in (self.stratified, self.crossed))
        if not excludes or self.permutation_p >= PERMUTATION_LEVEL:
            return "not significant"
        return "significant" if abs(self.difference) >= NEGLIGIBLE else "negligible"


def compare(scores: np.ndarray, reference: np.ndarray, traffic_seeds: int, weights: np.ndarray | None = None,
            reference_weights: np.ndarray | None = None, resamples: int = RESAMPLES, seed: int = 0) -> Comparison:
    """:class:`Comparison` of two seeds × cells matrices paired row by row (the same training seed)
    and column by column (the same cell); ``traffic_seeds``: the fewest episodes a cell had."""
    x, y = _matrix(scores), _matrix(reference)
    if x.shape != y.shape:
        raise ValueError(f"paired matrices must have one shape, got {x.shape} and {y.shape}")
    wx = None if weights is None else _matrix(weights)
    wy = None if reference_weights is None else _matrix(reference_weights)

    def per_seed(m: np.ndarray, w: np.ndarray | None) -> np.ndarray:
        return m.mean(1) if w is None else (m * w).sum(1) / np.maximum(w.sum(1), 1e-12)

    seed_diff = per_seed(x, wx) - per_seed(y, wy)
    up, down, pairs_p = sign_test(x - y)
    intervals: dict[str, tuple[float, float] | None] = {"stratified": None, "crossed": None}
    if x.shape[0] >= MIN_SEEDS:
        intervals = {s: bootstrap_interval(x, s, wx, y, wy, resamples=resamples, seed=seed)
                     for s in ("stratified", "crossed")}
    return Comparison(float(_weighted_mean(x, wx) - _weighted_mean(y, wy)), tuple(float(d) for d in seed_diff),
                      permutation_test(seed_diff, resamples, seed), sign_test(seed_diff)[2], up, down, pairs_p,
                      traffic_seeds=int(traffic_seeds), **intervals)


def band(sample: Sequence[float], resamples: int = RESAMPLES, seed: int = 0) -> tuple[float, float, float]:
    """(mean, low, high) of one point of a learning curve over seeds: the 95 % percentile bootstrap
    of the mean at :data:`MIN_SEEDS` seeds or more, else the seeds' range (what such a bootstrap is)."""
    x = np.asarray(sample, dtype=float)
    if len(x) < MIN_SEEDS or np.all(x == x[0]):
        return float(x.mean()), float(x.min()), float(x.max())
    low, high = bootstrap_interval(x[:, None], "stratified", resamples=resamples, seed=seed)
    return float(x.mean()), low, high


def fmt_p(p: float) -> str:
    """A p-value in three significant digits (``0.0625``, ``1``)."""
    return "1" if p >= 0.9995 else f"{p:.3g}"
