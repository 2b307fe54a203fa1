"""The grid statistics against hand computations: exact permutation and sign tests, both
bootstraps (by enumerating small cases), and the words a report may use at each sample size —
"k of n seeds" and no interval below five seeds, an interval from five."""
import itertools

import numpy as np
import pytest

from drivesim.experiments.stats import (MIN_SEEDS, band, bootstrap_interval, compare, interquartile_mean, min_permutation_p,
                               permutation_test, resample, sign_test, summarise)


def test_exact_sign_and_permutation_tests_by_hand():
    # 3 of 3 seeds higher: sign p = 2 * (1/2)^3; of the 8 sign flips, the observed and its mirror are as extreme
    assert sign_test([0.1, 0.2, 0.3]) == (3, 0, 0.25)
    assert permutation_test([0.1, 0.2, 0.3]) == 0.25 == min_permutation_p(3)
    # 5 of 5 higher: 2/32 each, the floor of an exact two-sided test over 5 seeds
    assert sign_test([1, 2, 3, 4, 5])[2] == pytest.approx(0.0625) and permutation_test([1, 2, 3, 4, 5]) == 0.0625
    # [3, -1, 2, 2] sums to 6; of the 16 flips only (+, +, +, +) = 6 and (+, -, +, +) = 8 reach |sum| >= 6,
    # with their two mirrors: 4 of 16
    assert permutation_test([3.0, -1.0, 2.0, 2.0]) == 4 / 16
    assert sign_test([1.0, -1.0, 0.0, 2.0]) == (2, 1, 1.0)  # the tie is dropped: 2 of 3, p = 2 * P(X <= 1) = 1
    assert sign_test([0.0, 0.0]) == (0, 0, 1.0)


def test_the_stratified_bootstrap_resamples_seeds_within_each_cell_and_the_crossed_one_both():
    rng = np.random.default_rng(0)
    rows, cols = resample(3, 4, "stratified", 500, rng)
    assert (cols == np.arange(4)).all()  # every cell kept, each its own seeds
    assert any(len(set(rows[r, :, 0])) != len(set(rows[r, :, 1])) or (rows[r, :, 0] != rows[r, :, 1]).any()
               for r in range(500))
    rows, cols = resample(3, 4, "crossed", 500, rng)
    assert (rows == rows[:, :, :1]).all() and (cols == cols[:, :1, :]).all()  # one seed draw for all cells, and cells
    assert not (cols == np.arange(4)).all()


def test_a_one_cell_bootstrap_matches_the_exact_bootstrap_distribution():
    """Seeds [1, 2, 3, 4, 5] on one cell: all 5^5 resamples enumerated by hand."""
    x = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    means = np.array([np.mean(r) for r in itertools.product(x, repeat=5)])
    low, high = np.quantile(means, [0.025, 0.975])
    got = bootstrap_interval(x[:, None], "stratified", resamples=40_000)
    assert got[0] == pytest.approx(low, abs=0.21) and got[1] == pytest.approx(high, abs=0.21)  # atoms 0.2 apart


def test_the_two_bootstraps_differ_where_a_seed_is_good_everywhere():
    """Two cells, five seeds; seed effects shared by both cells. The crossed bootstrap keeps a
    seed's cells together, so its interval is wider than the stratified one, which treats the
    cells' draws as independent."""
    seed_effect = np.array([-2.0, -1.0, 0.0, 1.0, 2.0])
    x = np.stack([seed_effect, seed_effect + 0.1], axis=1)
    strat = bootstrap_interval(x, "stratified", resamples=20_000)
    crossed = bootstrap_interval(x, "crossed", resamples=20_000)
    assert crossed[1] - crossed[0] > 1.2 * (strat[1] - strat[0])


def test_three_seeds_give_k_of_n_and_no_interval_five_give_one():
    three = compare(np.array([[0.6, 0.5], [0.7, 0.6], [0.8, 0.9]]), np.array([[0.5, 0.5], [0.6, 0.5], [0.6, 0.7]]),
                    traffic_seeds=3)
    assert three.seeds_words() == "3 of 3 seeds higher" and three.stratified is None and three.crossed is None
    assert three.interval_text() == "–" and three.verdict().startswith("not tested (3 seeds")
    assert three.permutation_p == 0.25 and three.sign_p == 0.25
    assert (three.pairs_higher, three.pairs_lower) == (5, 0)
    s = summarise(np.array([[0.3], [0.5], [0.4]]))
    assert s.text() == "0.400 (3 seeds: 0.300–0.500)" and "[" not in s.text()
    assert summarise(np.array([[0.7]])).text() == "0.700 (1 seed)"
    # the 3-seed percentile bootstrap is the range: what the words replace
    assert band([0.3, 0.5, 0.4]) == (pytest.approx(0.4), 0.3, 0.5)

    rng = np.random.default_rng(1)
    base = rng.uniform(0.3, 0.5, size=(MIN_SEEDS, 4))
    five = compare(base + 0.1 + rng.normal(0, 0.01, size=base.shape), base, traffic_seeds=3)
    assert five.stratified is not None and five.stratified[0] > 0 and five.crossed[0] > 0
    assert five.verdict() == "significant" and five.seeds_words() == "5 of 5 seeds higher"
    assert five.permutation_p == 0.0625
    assert compare(base + 0.1, base, traffic_seeds=1).verdict().startswith("not tested")  # one traffic seed
    noisy = compare(base + rng.normal(0, 0.2, size=base.shape), base, traffic_seeds=3)
    assert noisy.verdict() == "not significant"
    # 4 of 5 seeds higher: the intervals may exclude 0, but the exact test over seeds (p 0.125) does not agree
    four = base + np.array([0.10, 0.12, 0.11, 0.09, -0.005])[:, None]
    mixed = compare(four, base, traffic_seeds=3)
    assert mixed.permutation_p == 0.125 and mixed.seeds_words() == "4 of 5 seeds higher, 1 lower"
    assert mixed.verdict() == "not significant"
    assert compare(base + 0.004, base, traffic_seeds=3).verdict() == "negligible"
    assert summarise(base).text().endswith("]") and summarise(base).stratified is not None


def test_weights_make_a_share_of_steps_weighted_by_steps():
    """Safe-gap shares 1.0 over 10 steps and 0.0 over 90: 0.1 of the steps, not 0.5."""
    s = summarise(np.array([[1.0, 0.0]]), weights=np.array([[10.0, 90.0]]))
    assert s.mean == pytest.approx(0.1) and s.seed_means == (pytest.approx(0.1),)
    c = compare(np.array([[1.0, 0.0]]), np.array([[0.0, 0.0]]), 3, np.array([[10.0, 90.0]]), np.array([[50, 50.0]]))
    assert c.difference == pytest.approx(0.1)


def test_the_interquartile_mean_and_bad_matrices():
    assert interquartile_mean([1, 2, 3, 4, 5, 6, 7, 100]) == 4.5  # the middle half: 3, 4, 5, 6
    with pytest.raises(ValueError, match="missing values"):
        summarise(np.array([[0.1, np.nan]]))
    with pytest.raises(ValueError, match="one shape"):
        compare(np.zeros((2, 2)), np.zeros((3, 2)), 3)
