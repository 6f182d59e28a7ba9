"""Simulated cruise and reconstruction errors."""
import numpy as np
import pytest

from pipeline.core.gp import SEKernel
from pipeline.core.reconstruction import (GridField, MapSetup, bilinear_water, cruise_noise, error_split,
                                         reconstruct, repeated_cruises, simulate_measurements,
                                         untouchable_error_bound, greedy_stations)


def _field(water=None):
    x = np.arange(0.125, 2.0, 0.25)
    y = np.arange(0.125, 1.5, 0.25)
    gx, gy = np.meshgrid(x, y)
    return GridField.from_arrays(x, y, 0.2 * gx + 0.1 * gy, water)


def test_bilinear_exact_on_linear_field():
    f = _field()
    pts = np.array([[0.3, 0.4], [1.1, 0.9], [0.2, 0.2]])
    np.testing.assert_allclose(bilinear_water(f, pts), 0.2 * pts[:, 0] + 0.1 * pts[:, 1], atol=1e-12)


def test_bilinear_ignores_land_cells():
    water = np.ones((6, 8), bool)
    water[1, 1] = False                               # the cell centred at (0.375, 0.375)
    f = _field(water)
    v = f.values.copy()
    v[1, 1] = 99.0                                   # a land value must never leak in
    f = GridField.from_arrays(f.x, f.y, v, water)
    out = bilinear_water(f, np.array([[0.3, 0.3], [0.375, 0.375]]))
    assert np.all(out < 1.0)
    water2 = np.zeros((6, 8), bool)
    water2[5, 7] = True                               # only one water cell: nearest-water fallback
    g = GridField.from_arrays(f.x, f.y, v, water2)
    assert bilinear_water(g, np.array([[0.2, 0.2]]))[0] == pytest.approx(v[5, 7])


def test_noise_is_seeded():
    f = _field()
    m = np.array([[0.5, 0.5], [1.0, 1.0]])
    a = simulate_measurements(f, m, 1e-2, seed=3)
    b = simulate_measurements(f, m, 1e-2, seed=3)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, simulate_measurements(f, m, 1e-2, seed=4))


def _setup(prior=0.1):
    f = _field()
    imp = np.ones_like(f.values)
    imp[:, :4] = 3.0
    return MapSetup.from_fields(f, imp, prior), imp


def test_weighted_rmse_definition():
    setup, imp = _setup()
    f = setup.truth
    k = SEKernel(0.5, 0.05, 1e-4)
    meas = np.array([[0.4, 0.4], [1.5, 1.0], [1.0, 0.7]])
    tp = np.array([[0.5, 0.5], [1.2, 1.2]])
    y = simulate_measurements(f, meas, k.noise_variance, seed=0)
    rec = reconstruct(setup, k, meas, y, tp)
    w = imp[f.water] / imp[f.water].sum()
    # the definition, computed independently with numpy
    kxx = k(meas, meas) + k.noise_variance * np.eye(3)
    mean = 0.1 + k(setup.xy, meas) @ np.linalg.solve(kxx, y - 0.1)
    assert rec.metrics["weighted_rmse"] == pytest.approx(np.sqrt(np.sum(w * (mean - setup.truth_values) ** 2)))
    assert rec.weighted_sq_error.sum() == pytest.approx(rec.metrics["weighted_rmse"] ** 2)
    assert setup.weights.sum() == pytest.approx(1.0)
    assert rec.to_grid(rec.mean).shape == f.values.shape
    var = k.variance - np.sum(k(setup.xy, meas) * np.linalg.solve(kxx, k(meas, setup.xy)).T, axis=1)
    assert rec.metrics["expected_weighted_rmse"] == pytest.approx(np.sqrt(np.sum(w * var)))
    assert setup.prior_weighted_rmse == pytest.approx(np.sqrt(np.sum(w * (0.1 - setup.truth_values) ** 2)))
    # more measurements near the truth lower the error
    dense = np.array([[x, y] for x in np.linspace(0.2, 1.8, 6) for y in np.linspace(0.2, 1.3, 5)])
    rec2 = reconstruct(setup, k, dense, simulate_measurements(f, dense, k.noise_variance, seed=0), tp)
    assert rec2.metrics["weighted_rmse"] < rec.metrics["weighted_rmse"]
    assert rec2.metrics["expected_weighted_rmse"] < rec.metrics["expected_weighted_rmse"]


def test_repeated_cruises_equal_one_reconstruction_per_seed():
    setup, _ = _setup()
    k = SEKernel(0.5, 0.05, 1e-3)
    meas = np.array([[0.4, 0.4], [1.5, 1.0], [1.0, 0.7], [0.7, 1.1]])
    tp = np.array([[0.5, 0.5], [1.2, 1.2]])
    e = repeated_cruises(setup, k, meas, tp, [3, 4, 5])
    for i, s in enumerate([3, 4, 5]):
        one = reconstruct(setup, k, meas, simulate_measurements(setup.truth, meas, k.noise_variance, s), tp)
        assert e.weighted_rmse[i] == pytest.approx(one.metrics["weighted_rmse"], rel=1e-10)
        assert e.rmse_test_points[i] == pytest.approx(one.metrics["rmse_test_points"], rel=1e-10)
    assert len(set(np.round(e.weighted_rmse, 12))) == 3          # the seeds differ
    summ = e.summary()
    assert summ["n_cruises"] == 3 and summ["weighted_rmse"] == pytest.approx(e.weighted_rmse.mean())


def test_noise_is_shared_by_routes_with_the_same_seed():
    a, b = cruise_noise(5, 0.01, 7), cruise_noise(9, 0.01, 7)
    np.testing.assert_array_equal(a, b[:5])                       # common random numbers
    assert not np.allclose(cruise_noise(5, 0.01, 8), a)


def test_error_split_and_bound():
    setup, _ = _setup()
    k = SEKernel(0.3, 0.05, 1e-3)
    meas = np.array([[0.3, 0.3], [0.5, 0.4]])
    rec = reconstruct(setup, k, meas, simulate_measurements(setup.truth, meas, k.noise_variance, 0))
    sp = error_split(rec, meas, 0.6)
    assert sp["near_sq_error"] + sp["far_sq_error"] == pytest.approx(rec.weighted_sq_error.sum())
    assert sp["near_weight_share"] + sp["far_weight_share"] == pytest.approx(1.0)
    near = np.min(np.linalg.norm(setup.xy[:, None] - meas[None], axis=2), axis=1) <= 0.6
    assert sp["near_weight_share"] == pytest.approx(setup.weights[near].sum())
    # a longer budget can see more, never less; the bound is a share in [0, 1]
    b1 = untouchable_error_bound(setup, 0.5, 0.3)
    b2 = untouchable_error_bound(setup, 3.0, 0.3)
    assert 0.0 <= b2["untouchable_share"] <= b1["untouchable_share"] <= 1.0
    assert b2["max_weight_share_seen"] >= b1["max_weight_share_seen"]
    # no route of this budget sees more than the bound allows: any route's near error within its band
    # is at most the prior-map error the best band could hold
    prior_err = setup.weights * (setup.prior_mean - setup.truth_values) ** 2
    route_band = np.min(np.linalg.norm(setup.xy[:, None] - np.array([[0.2, 0.2], [0.6, 0.2]])[None], axis=2),
                        axis=1) <= 0.3
    assert prior_err[route_band].sum() <= prior_err.sum() * (1 - b1["untouchable_share"]) + 1e-15


def test_greedy_stations_lower_the_expected_error_more_than_a_line():
    setup, _ = _setup()
    k = SEKernel(0.3, 0.05, 1e-3)
    got = greedy_stations(setup, k, [3, 6])
    assert set(got) == {3, 6} and got[3].shape == (3, 2)
    np.testing.assert_array_equal(got[6][:3], got[3])                # one greedy order
    line = np.column_stack([np.linspace(0.2, 1.8, 6), np.full(6, 0.7)])
    tp = np.array([[0.5, 0.5]])
    e_g = repeated_cruises(setup, k, got[6], tp, [0])
    e_l = repeated_cruises(setup, k, line, tp, [0])
    assert e_g.expected_weighted_rmse < e_l.expected_weighted_rmse
    # the first pick is the single best station (brute force over the cells)
    one = [repeated_cruises(setup, k, setup.xy[i:i + 1], tp, [0]).expected_weighted_rmse
           for i in range(len(setup.xy))]
    first = repeated_cruises(setup, k, got[3][:1], tp, [0]).expected_weighted_rmse
    assert first == pytest.approx(min(one), rel=1e-12)
