"""Paired comparisons over repeated cruises."""
import numpy as np
import pytest

from pipeline.experiments.cruises import cruise_seeds, paired_difference


def test_seeds():
    assert cruise_seeds(3, 4) == [3, 4, 5, 6]


def test_paired_difference_detects_a_shift_and_not_noise():
    rng = np.random.default_rng(0)
    b = 1.0 + 0.01 * rng.standard_normal(30)
    a = b - 0.05 + 0.001 * rng.standard_normal(30)                 # 5% lower, paired
    d = paired_difference(a, b, seed=1, n_boot=2000)
    assert d["ci_high"] < 0 and d["excludes_zero"] and d["wilcoxon_p"] < 1e-4 and d["n_cruises"] == 30
    assert d["relative"] == pytest.approx(-0.05, abs=0.005)
    assert d["relative_ci_low"] <= d["relative"] <= d["relative_ci_high"]
    same = paired_difference(b + 0.001 * rng.standard_normal(30), b, seed=1, n_boot=2000)
    assert same["ci_low"] < 0 < same["ci_high"] and not same["excludes_zero"]
    # deterministic for a seed
    assert paired_difference(a, b, seed=1, n_boot=500) == paired_difference(a, b, seed=1, n_boot=500)


def test_identical_routes_give_zero():
    b = np.linspace(1, 2, 10)
    d = paired_difference(b, b, seed=0, n_boot=200)
    assert d["mean_difference"] == 0 and d["wilcoxon_p"] == 1.0 and not d["excludes_zero"]
