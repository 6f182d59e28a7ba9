"""Simulated cruise and reconstruction error: how well a route's measurements teach the GP the field.

The *simulated cruise* reads the truth field at a route's measurement points
(bilinear interpolation on the planning grid over water cells only) and adds
Gaussian noise of the kernel's noise variance (seeded). The GP with the
scenario's fitted kernel and a constant prior mean then gives a posterior mean
and variance over every water cell of the grid.

Per route (:func:`evaluate_reconstruction`):

* ``rmse_test_points``: RMSE of the posterior mean against the (interpolated)
  truth at the scenario's test points;
* ``weighted_rmse``: the importance-weighted RMSE over the grid,
  ``sqrt(sum_j I~(x_j) (mu(x_j) - f(x_j))^2)`` with ``I~ = I / sum_j I(x_j)``
  over the water cells (the paper's definition);
* ``posterior_trace``: the trace of the posterior covariance at the test points
  (the planning objective J);
* mean posterior standard deviations at the test points and over the grid.

Everything is in field units (sea-ice fraction) and planning units.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .gp import SEKernel, posterior_mean_var, posterior_trace

__all__ = ["GridField", "bilinear_water", "simulate_measurements", "evaluate_reconstruction",
           "Reconstruction"]


@dataclass(frozen=True)
class GridField:
    """A field on a regular planning grid: cell-centre coordinates ``x`` (nx,),
    ``y`` (ny,) ascending, ``values`` (ny, nx) and a boolean ``water`` mask (ny, nx)."""

    x: np.ndarray
    y: np.ndarray
    values: np.ndarray
    water: np.ndarray

    @classmethod
    def from_arrays(cls, x, y, values, water=None) -> "GridField":
        x, y = np.asarray(x, float), np.asarray(y, float)
        v = np.asarray(values, float)
        w = np.isfinite(v) if water is None else (np.asarray(water).astype(bool) & np.isfinite(v))
        if v.shape != (len(y), len(x)):
            raise ValueError(f"values must have shape (len(y), len(x)) = {(len(y), len(x))}, got {v.shape}")
        if not (np.all(np.diff(x) > 0) and np.all(np.diff(y) > 0)):
            raise ValueError("grid coordinates must be strictly ascending")
        return cls(x, y, v, w)

    def water_points(self) -> tuple[np.ndarray, np.ndarray]:
        """Cell centres (g, 2) and values (g,) of the water cells."""
        gx, gy = np.meshgrid(self.x, self.y)
        m = self.water
        return np.column_stack([gx[m], gy[m]]), self.values[m]


def bilinear_water(field: GridField, pts: np.ndarray) -> np.ndarray:
    """Bilinear interpolation (n,) of ``field`` at ``pts`` (n, 2) using water cells only.

    The four surrounding cell centres are weighted bilinearly; land cells get
    weight zero and the remaining weights are renormalised. A point whose four
    neighbours are all land (or that lies outside the grid's cell centres)
    takes the value of the nearest water cell.
    """
    pts = np.asarray(pts, float).reshape(-1, 2)
    x, y, v, w = field.x, field.y, field.values, field.water
    ix = np.clip(np.searchsorted(x, pts[:, 0]) - 1, 0, len(x) - 2)
    iy = np.clip(np.searchsorted(y, pts[:, 1]) - 1, 0, len(y) - 2)
    tx = np.clip((pts[:, 0] - x[ix]) / (x[ix + 1] - x[ix]), 0.0, 1.0)
    ty = np.clip((pts[:, 1] - y[iy]) / (y[iy + 1] - y[iy]), 0.0, 1.0)
    num = np.zeros(len(pts))
    den = np.zeros(len(pts))
    for dx, dy, wt in ((0, 0, (1 - tx) * (1 - ty)), (1, 0, tx * (1 - ty)),
                       (0, 1, (1 - tx) * ty), (1, 1, tx * ty)):
        ok = w[iy + dy, ix + dx]
        val = np.where(ok, v[iy + dy, ix + dx], 0.0)
        num += np.where(ok, wt, 0.0) * val
        den += np.where(ok, wt, 0.0)
    out = np.full(len(pts), np.nan)
    good = den > 1e-12
    out[good] = num[good] / den[good]
    if not good.all():
        from scipy.spatial import cKDTree

        xy, val = field.water_points()
        out[~good] = val[cKDTree(xy).query(pts[~good])[1]]
    return out


def simulate_measurements(field: GridField, measurements: np.ndarray, noise_variance: float,
                          seed: int) -> np.ndarray:
    """The simulated cruise: truth at ``measurements`` (n, 2) plus N(0, noise_variance) noise."""
    rng = np.random.default_rng(seed)
    truth = bilinear_water(field, measurements)
    return truth + rng.normal(0.0, np.sqrt(float(noise_variance)), size=truth.shape)


@dataclass
class Reconstruction:
    """Scalar errors (``metrics``) and the water-cell arrays behind the maps."""

    metrics: dict
    grid_xy: np.ndarray          # (g, 2) water-cell centres
    truth: np.ndarray            # (g,)
    mean: np.ndarray             # (g,) posterior mean
    var: np.ndarray              # (g,) posterior variance
    weights: np.ndarray          # (g,) normalised importance I~ (sums to 1)

    @property
    def weighted_sq_error(self) -> np.ndarray:
        """Per-cell contribution ``I~ (mu - f)^2`` (g,) to the squared weighted RMSE."""
        return self.weights * (self.mean - self.truth) ** 2

    def to_grid(self, values: np.ndarray, field: GridField) -> np.ndarray:
        """Scatter per-water-cell ``values`` back onto the grid (NaN on land)."""
        out = np.full(field.values.shape, np.nan)
        out[field.water] = values
        return out


def evaluate_reconstruction(kernel: SEKernel, measurements: np.ndarray, test_points: np.ndarray,
                            truth: GridField, importance: np.ndarray, *, prior_mean: float,
                            seed: int) -> Reconstruction:
    """Simulated cruise along ``measurements`` and the errors listed in the module docstring.

    ``importance`` (ny, nx) is the importance field I on the truth grid; its
    water cells are normalised to sum to one (cells where it is not finite
    count as zero).
    """
    meas = np.asarray(measurements, float).reshape(-1, 2)
    tp = np.asarray(test_points, float).reshape(-1, 2)
    y = simulate_measurements(truth, meas, kernel.noise_variance, seed)
    xy, f = truth.water_points()
    imp = np.asarray(importance, float)[truth.water]
    imp = np.where(np.isfinite(imp) & (imp > 0), imp, 0.0)
    if imp.sum() <= 0:
        raise ValueError("the importance field has no positive weight on water cells")
    wts = imp / imp.sum()
    mean, var = posterior_mean_var(kernel, meas, y, xy, prior_mean=prior_mean)
    f_tp = bilinear_water(truth, tp)
    mean_tp, var_tp = posterior_mean_var(kernel, meas, y, tp, prior_mean=prior_mean)
    prior_err = float(np.sqrt(np.sum(wts * (prior_mean - f) ** 2)))
    metrics = {
        "rmse_test_points": float(np.sqrt(np.mean((mean_tp - f_tp) ** 2))),
        "weighted_rmse": float(np.sqrt(np.sum(wts * (mean - f) ** 2))),
        "rmse_grid": float(np.sqrt(np.mean((mean - f) ** 2))),
        "posterior_trace": float(posterior_trace(kernel, meas, tp)),
        "mean_std_test_points": float(np.mean(np.sqrt(var_tp))),
        "mean_std_grid": float(np.mean(np.sqrt(var))),
        "prior_weighted_rmse": prior_err,
        "n_water_cells": int(len(f)),
        "prior_mean": float(prior_mean),
        "noise_seed": int(seed),
    }
    return Reconstruction(metrics, xy, f, mean, var, wts)
