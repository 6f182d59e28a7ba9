"""Paired statistics: intervals cover what they should, are seeded, and treat unverified results as worst."""
import math

import numpy as np
import pytest
from scipy.stats import wilcoxon

from pipeline.experiments import stats
from pipeline.stages.params import StatisticsParams

#: the interval level of the ``statistics`` params section
LEVEL = StatisticsParams().level


def test_median_ci_contains_median_and_is_seeded():
    x = np.random.default_rng(1).normal(10.0, 2.0, size=40)
    s = stats.median_ci(x, seed=3, n_boot=500, level=LEVEL)
    assert s.n == 40 and s.ci_low <= s.estimate <= s.ci_high
    assert s.estimate == pytest.approx(np.median(x))
    assert s == stats.median_ci(x, seed=3, n_boot=500, level=LEVEL)
    assert s != stats.median_ci(x, seed=4, n_boot=500, level=LEVEL)
    assert math.isnan(s.p_value)


def test_paired_difference_detects_shift_and_matches_scipy():
    rng = np.random.default_rng(0)
    b = rng.normal(5.0, 1.0, size=30)
    a = b - 0.5 + rng.normal(0, 0.1, size=30)
    s = stats.paired_difference(a, b, seed=0, n_boot=1000, level=LEVEL)
    assert s.estimate == pytest.approx(np.mean(a - b))
    assert s.ci_high < 0 < 0.6 + s.ci_low           # the interval excludes zero and contains -0.5
    assert s.ci_low < -0.5 < s.ci_high
    assert s.p_value == pytest.approx(wilcoxon(a - b).pvalue)
    same = stats.paired_difference(b, b, seed=0, n_boot=100, level=LEVEL)
    assert same.estimate == 0 and same.p_value == 1.0


def test_paired_difference_is_paired_not_two_sample():
    # a large spread between pairs, a constant small shift inside each pair: only a paired
    # interval excludes zero
    b = np.linspace(0.0, 100.0, 25)
    a = b + 1.0
    s = stats.paired_difference(a, b, seed=0, n_boot=200, level=LEVEL, statistic="median")
    assert s.ci_low == pytest.approx(1.0) and s.ci_high == pytest.approx(1.0)


def test_ratio_and_win_rate_with_unverified_results():
    a = np.array([1.0, 2.0, 3.0, np.inf, 5.0])
    b = np.array([2.0, 2.0, np.inf, 1.0, 10.0])
    r = stats.paired_ratio(a, b, seed=0, n_boot=200, level=LEVEL)
    # ratios 0.5, 1, 0 (a verified, b not), inf (a unverified), 0.5 -> median 0.5
    assert r.estimate == pytest.approx(0.5) and r.n == 5
    w = stats.win_rate(a, b, seed=0, n_boot=200, level=LEVEL)
    assert w.estimate == pytest.approx(3 / 5)        # wins on 0, 2, 4; tie on 1; loss on 3
    assert 0.0 <= w.ci_low <= w.estimate <= w.ci_high <= 1.0
    both = stats.win_rate([np.inf], [np.inf], seed=0, n_boot=10, level=LEVEL)
    assert both.estimate == 0.0


def test_win_rate_interval_narrows_with_more_pairs():
    rng = np.random.default_rng(2)
    widths = []
    for n in (20, 200):
        b = rng.normal(size=n)
        a = b + rng.normal(-0.3, 1.0, size=n)
        w = stats.win_rate(a, b, seed=0, n_boot=1000, level=LEVEL)
        widths.append(w.ci_high - w.ci_low)
    assert widths[1] < widths[0] / 2


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="equal lengths"):
        stats.paired_ratio([1.0], [1.0, 2.0], seed=0, n_boot=10, level=LEVEL)
    with pytest.raises(ValueError, match="NaN"):
        stats.win_rate([math.nan], [1.0], seed=0, n_boot=10, level=LEVEL)
    with pytest.raises(ValueError, match="finite"):
        stats.paired_difference([np.inf], [1.0], seed=0, n_boot=10, level=LEVEL)
    with pytest.raises(ValueError, match="statistic"):
        stats.paired_difference([1.0], [1.0], seed=0, n_boot=10, level=LEVEL, statistic="mode")
    empty = stats.median_ci([], seed=0, n_boot=10, level=LEVEL)
    assert empty.n == 0 and math.isnan(empty.estimate)
    assert set(stats.median_ci([1.0, 2.0], seed=0, n_boot=10, level=LEVEL).as_dict("J_")) == {
        "J_estimate", "J_ci_low", "J_ci_high", "J_p_value", "J_n"}


def test_ratio_of_medians_resamples_pairs():
    rng = np.random.default_rng(5)
    b = rng.lognormal(0.0, 1.0, size=50)
    a = 20.0 * b                          # a constant speed-up of 20 on every pair
    s = stats.ratio_of_medians(a, b, seed=0, n_boot=500, level=LEVEL)
    assert s.estimate == pytest.approx(20.0)
    assert s.ci_low == pytest.approx(20.0) and s.ci_high == pytest.approx(20.0)
    with pytest.raises(ValueError, match="positive"):
        stats.ratio_of_medians([0.0], [1.0], seed=0, n_boot=10, level=LEVEL)
