"""Gaussian-process model: squared-exponential kernel, posterior trace, maps, fitting.

All arrays are in planning units (see :mod:`pipeline.scenario`). Points are
``(n, 2)`` float arrays. The objective every planner is scored on is
:func:`posterior_trace`, the trace of the GP posterior covariance at the test
points given noisy measurements.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import cho_factor, cho_solve, solve_triangular

__all__ = [
    "SEKernel",
    "posterior_trace",
    "posterior_trace_batch",
    "posterior_covariance",
    "posterior_mean_var",
    "fit_hyperparameters",
]


@dataclass(frozen=True)
class SEKernel:
    """Squared-exponential kernel ``k(x, x') = s2 exp(-|x - x'|^2 / (2 l^2))``.

    Attributes
    ----------
    lengthscale : float
        ``l`` in planning units.
    variance : float
        Signal variance ``s2`` (field units squared).
    noise_variance : float
        Measurement noise variance ``s_eps^2`` (field units squared).
    """

    lengthscale: float
    variance: float
    noise_variance: float

    def __call__(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Kernel matrix between ``a`` (n, 2) and ``b`` (m, 2); returns (n, m)."""
        a = np.asarray(a, dtype=float).reshape(-1, 2)
        b = np.asarray(b, dtype=float).reshape(-1, 2)
        d2 = (
            np.sum(a * a, axis=1)[:, None]
            + np.sum(b * b, axis=1)[None, :]
            - 2.0 * a @ b.T
        )
        np.maximum(d2, 0.0, out=d2)
        return self.variance * np.exp(-0.5 * d2 / self.lengthscale**2)

    def influence_radius(self, eps: float) -> float:
        """Distance beyond which ``k`` falls below ``eps``: ``l sqrt(2 log(s2/eps))``.

        ``eps`` must lie in ``(0, s2)``.
        """
        if not 0.0 < eps < self.variance:
            raise ValueError(f"eps must lie in (0, s2={self.variance}), got {eps}")
        return float(self.lengthscale * np.sqrt(2.0 * np.log(self.variance / eps)))

    def as_dict(self) -> dict:
        return {
            "lengthscale": float(self.lengthscale),
            "variance": float(self.variance),
            "noise_variance": float(self.noise_variance),
        }


def _noisy_cholesky(kernel: SEKernel, x: np.ndarray):
    kxx = kernel(x, x)
    kxx[np.diag_indices_from(kxx)] += kernel.noise_variance
    return cho_factor(kxx, lower=True, check_finite=False)


def _weights(t: np.ndarray, weights) -> np.ndarray | None:
    """``weights`` as an (m,) float array matching ``t`` (m, 2), or None (all ones)."""
    if weights is None:
        return None
    w = np.asarray(weights, dtype=float).reshape(-1)
    if w.shape[0] != t.shape[0]:
        raise ValueError(f"{w.shape[0]} test weights for {t.shape[0]} test points")
    return w


def posterior_trace(kernel: SEKernel, x: np.ndarray, t: np.ndarray, weights=None) -> float:
    """Weighted trace of the posterior covariance at ``t`` (m, 2) given measurements at ``x`` (n, 2).

    ``sum_j w_j (K_TT - K_TX (K_XX + s_eps^2 I)^-1 K_XT)_jj`` with test weights
    ``w`` (m,) (``None``: all ones, the plain trace); with no measurements this is
    ``s2 sum_j w_j``. Cost O(n^3 + n^2 m).
    """
    t = np.asarray(t, dtype=float).reshape(-1, 2)
    w_t = _weights(t, weights)
    prior = (t.shape[0] if w_t is None else float(np.sum(w_t))) * kernel.variance
    x = np.asarray(x, dtype=float).reshape(-1, 2)
    if x.shape[0] == 0:
        return float(prior)
    c, lower = _noisy_cholesky(kernel, x)
    w = solve_triangular(c, kernel(x, t), lower=lower, check_finite=False)
    red = np.sum(w * w, axis=0)
    return float(prior - (np.sum(red) if w_t is None else red @ w_t))


def posterior_trace_batch(kernel: SEKernel, x: np.ndarray, t: np.ndarray, weights=None) -> np.ndarray:
    """Weighted posterior traces (b,) at ``t`` (m, 2) for ``b`` measurement sets ``x`` (b, n, 2)
    at once (as :func:`posterior_trace`, batched through numpy's stacked Cholesky)."""
    def k(a, c):
        d2 = (np.sum(a * a, axis=-1)[..., :, None] + np.sum(c * c, axis=-1)[..., None, :]
              - 2.0 * a @ np.swapaxes(c, -1, -2))
        return kernel.variance * np.exp(-0.5 * np.maximum(d2, 0.0) / kernel.lengthscale**2)

    t = np.asarray(t, dtype=float).reshape(-1, 2)
    w_t = _weights(t, weights)
    kxx = k(x, x) + kernel.noise_variance * np.eye(x.shape[1])
    kxt = k(x, t[None])
    chol = np.linalg.cholesky(kxx)
    # trace reduction = sum(kxt * kxx^-1 kxt) = |L^-1 kxt|_F^2 (columns weighted by w)
    w = np.linalg.solve(chol, kxt)
    if w_t is None:
        return len(t) * kernel.variance - np.sum(w * w, axis=(1, 2))
    return float(np.sum(w_t)) * kernel.variance - np.sum(w * w, axis=1) @ w_t


def posterior_covariance(kernel: SEKernel, x: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Posterior covariance matrix (m, m) at ``t`` given measurements at ``x``."""
    t = np.asarray(t, dtype=float).reshape(-1, 2)
    ktt = kernel(t, t)
    x = np.asarray(x, dtype=float).reshape(-1, 2)
    if x.shape[0] == 0:
        return ktt
    c, lower = _noisy_cholesky(kernel, x)
    w = solve_triangular(c, kernel(x, t), lower=lower, check_finite=False)
    return ktt - w.T @ w


def posterior_mean_var(
    kernel: SEKernel, x: np.ndarray, y: np.ndarray, grid: np.ndarray, prior_mean: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Posterior mean and marginal variance on ``grid`` (g, 2).

    ``x`` (n, 2) are measurement locations with values ``y`` (n,);
    ``prior_mean`` is a constant prior mean. Returns two (g,) arrays.
    """
    grid = np.asarray(grid, dtype=float).reshape(-1, 2)
    x = np.asarray(x, dtype=float).reshape(-1, 2)
    y = np.asarray(y, dtype=float).reshape(-1)
    if x.shape[0] == 0:
        return np.full(grid.shape[0], prior_mean), np.full(grid.shape[0], kernel.variance)
    c, lower = _noisy_cholesky(kernel, x)
    kxg = kernel(x, grid)
    mean = prior_mean + kxg.T @ cho_solve((c, lower), y - prior_mean, check_finite=False)
    w = solve_triangular(c, kxg, lower=lower, check_finite=False)
    var = kernel.variance - np.sum(w * w, axis=0)
    return mean, np.maximum(var, 0.0)


def fit_hyperparameters(
    points: np.ndarray,
    values: np.ndarray,
    *,
    n_restarts: int = 2,
    seed: int = 0,
    lengthscale_bounds: tuple[float, float] = (1e-2, 1e2),
    variance_bounds: tuple[float, float] = (1e-4, 1e2),
    noise_bounds: tuple[float, float] = (1e-6, 1e0),
) -> tuple[SEKernel, dict]:
    """Fit ``s2``, ``l`` and noise by maximising the marginal likelihood.

    Uses scikit-learn's ``GaussianProcessRegressor`` with
    ``ConstantKernel * RBF + WhiteKernel`` on ``values - mean(values)``.

    Parameters
    ----------
    points : (n, 2) locations in planning units.
    values : (n,) field values.

    Returns
    -------
    kernel : the fitted :class:`SEKernel`.
    info : dict with ``log_marginal_likelihood``, ``mean`` and ``n_points``.
    """
    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

    points = np.asarray(points, dtype=float).reshape(-1, 2)
    values = np.asarray(values, dtype=float).reshape(-1)
    mean = float(values.mean())
    base = ConstantKernel(max(values.var(), variance_bounds[0]), variance_bounds) * RBF(
        1.0, lengthscale_bounds
    ) + WhiteKernel(1e-2, noise_bounds)
    gpr = GaussianProcessRegressor(
        kernel=base, normalize_y=False, n_restarts_optimizer=n_restarts, random_state=seed
    )
    gpr.fit(points, values - mean)
    k = gpr.kernel_
    fitted = SEKernel(
        lengthscale=float(k.k1.k2.length_scale),
        variance=float(k.k1.k1.constant_value),
        noise_variance=float(k.k2.noise_level),
    )
    info = {
        "log_marginal_likelihood": float(gpr.log_marginal_likelihood_value_),
        "mean": mean,
        "n_points": int(points.shape[0]),
    }
    return fitted, info
