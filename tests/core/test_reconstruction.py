"""Simulated cruise and reconstruction errors."""
import numpy as np
import pytest

from pipeline.core.gp import SEKernel
from pipeline.core.reconstruction import GridField, bilinear_water, evaluate_reconstruction, simulate_measurements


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


def test_weighted_rmse_definition():
    f = _field()
    k = SEKernel(0.5, 0.05, 1e-4)
    imp = np.ones_like(f.values)
    imp[:, :4] = 3.0
    meas = np.array([[0.4, 0.4], [1.5, 1.0], [1.0, 0.7]])
    tp = np.array([[0.5, 0.5], [1.2, 1.2]])
    rec = evaluate_reconstruction(k, meas, tp, f, imp, prior_mean=0.1, seed=0)
    w = imp[f.water] / imp[f.water].sum()
    assert rec.metrics["weighted_rmse"] == pytest.approx(np.sqrt(np.sum(w * (rec.mean - rec.truth) ** 2)))
    assert rec.weighted_sq_error.sum() == pytest.approx(rec.metrics["weighted_rmse"] ** 2)
    assert rec.weights.sum() == pytest.approx(1.0)
    assert rec.to_grid(rec.mean, f).shape == f.values.shape
    # more measurements near the truth lower the error
    dense = np.array([[x, y] for x in np.linspace(0.2, 1.8, 6) for y in np.linspace(0.2, 1.3, 5)])
    rec2 = evaluate_reconstruction(k, dense, tp, f, imp, prior_mean=0.1, seed=0)
    assert rec2.metrics["weighted_rmse"] < rec.metrics["weighted_rmse"]
    assert rec2.metrics["posterior_trace"] < rec.metrics["posterior_trace"]
