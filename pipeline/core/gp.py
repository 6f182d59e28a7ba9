"""Gaussian-process model: squared-exponential kernel, posterior trace, maps, fitting.

All arrays are in planning units (see :mod:`pipeline.core.scenario`). Points are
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
    "IncrementalTrace",
    "screening_radius",
    "active_test_points",
    "SCREEN_RTOL",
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
        """Kernel matrix between ``a`` (n, 2) and ``b`` (m, 2); returns (n, m).

        One (n, m) buffer, updated in place (the arithmetic, and so every value, is
        that of ``s2 exp(-0.5 max(|a|^2 + |b|^2 - 2 a b^T, 0) / l^2)``).
        """
        a = np.asarray(a, dtype=float).reshape(-1, 2)
        b = np.asarray(b, dtype=float).reshape(-1, 2)
        cross = 2.0 * a @ b.T
        d2 = np.add.outer(np.sum(a * a, axis=1), np.sum(b * b, axis=1))
        d2 -= cross
        np.maximum(d2, 0.0, out=d2)
        d2 *= -0.5
        d2 /= self.lengthscale**2
        np.exp(d2, out=d2)
        d2 *= self.variance
        return d2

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


#: Relative accuracy of the test-point screening of :func:`posterior_trace` (see
#: :func:`screening_radius`): far below the 1e-8 the planners and the verifier need.
SCREEN_RTOL = 1e-14


def screening_radius(kernel: SEKernel, n: int, rtol: float = SCREEN_RTOL) -> float:
    """Distance (planning units) beyond which a test point's variance reduction is negligible.

    A test point ``t`` farther than ``r`` from all ``n`` measurements has kernel values
    ``k(x_i, t) <= delta s2`` with ``delta^2 = rtol s_eps^2 / (n s2)``, so its variance
    reduction ``k^T (K + s_eps^2 I)^-1 k <= |k|^2 / s_eps^2 <= rtol s2``: keeping its prior
    variance ``s2`` changes its term, and the (positively weighted) trace, by at most
    ``rtol`` relative. ``r = l sqrt(2 log(1 / delta))``.
    """
    delta2 = rtol * kernel.noise_variance / (max(int(n), 1) * kernel.variance)
    return float(kernel.lengthscale * np.sqrt(-np.log(min(delta2, 1.0))))


def active_test_points(kernel: SEKernel, x: np.ndarray, t: np.ndarray, rtol: float = SCREEN_RTOL) -> np.ndarray:
    """Boolean mask (m,) of the test points ``t`` (m, 2) within :func:`screening_radius` of some
    measurement in ``x`` (n, 2); the others keep their prior variance to ``rtol`` relative."""
    r = screening_radius(kernel, len(x), rtol)
    lo, hi = x.min(axis=0) - r, x.max(axis=0) + r
    idx = np.flatnonzero(np.all((t >= lo) & (t <= hi), axis=1))
    out = np.zeros(len(t), dtype=bool)
    if len(idx):
        from scipy.spatial import cKDTree

        d, _ = cKDTree(x).query(t[idx], k=1, distance_upper_bound=r)
        out[idx] = np.isfinite(d)
    return out


#: Below this many kernel entries (n m) :func:`posterior_trace` skips the screening: the
#: dense solve is cheaper than the search for near test points.
SCREEN_MIN_ENTRIES = 200_000


def posterior_trace(kernel: SEKernel, x: np.ndarray, t: np.ndarray, weights=None) -> float:
    """Weighted trace of the posterior covariance at ``t`` (m, 2) given measurements at ``x`` (n, 2).

    ``sum_j w_j (K_TT - K_TX (K_XX + s_eps^2 I)^-1 K_XT)_jj`` with test weights
    ``w`` (m,) (``None``: all ones, the plain trace); with no measurements this is
    ``s2 sum_j w_j``. Cost O(n^3 + n^2 m'), with ``m'`` the test points near the
    measurements (:func:`active_test_points`; the others keep their prior variance,
    to :data:`SCREEN_RTOL` relative, when the weights are positive).
    """
    t = np.asarray(t, dtype=float).reshape(-1, 2)
    w_t = _weights(t, weights)
    prior = (t.shape[0] if w_t is None else float(np.sum(w_t))) * kernel.variance
    x = np.asarray(x, dtype=float).reshape(-1, 2)
    if x.shape[0] == 0:
        return float(prior)
    if x.shape[0] * t.shape[0] >= SCREEN_MIN_ENTRIES and (w_t is None or np.all(w_t > 0)):
        near = active_test_points(kernel, x, t)
        if not near.all():
            t = t[near]
            w_t = None if w_t is None else w_t[near]
            if t.shape[0] == 0:
                return float(prior)
    c, lower = _noisy_cholesky(kernel, x)
    w = solve_triangular(c, kernel(x, t), lower=lower, check_finite=False)
    red = np.sum(w * w, axis=0)
    return float(prior - (np.sum(red) if w_t is None else red @ w_t))


class IncrementalTrace:
    """The weighted posterior trace of a growing and shrinking stack of measurements.

    Holds the Cholesky factor ``L`` (n, n) of ``K_XX + s_eps^2 I`` and ``V = L^-1 K_XT``
    (n, m) for the measurements pushed so far, in push order. Pushing ``k`` points is a
    block append (``O(k n (n + m) + k^3)``), popping is free (the leading block of a
    Cholesky factor is the factor of the leading measurements), and
    :meth:`trace_with` scores a candidate block on top of the stack without keeping
    it: a planner that moves one segment's samples conditions on the others once
    (push them) and re-scores only the moving block. The numbers equal
    :func:`posterior_trace` up to round-off.

    Parameters
    ----------
    kernel : the kernel.
    t : (m, 2) test points; ``weights`` (m,) or None (all ones).
    capacity : initial room for measurements (grows as needed).
    """

    def __init__(self, kernel: SEKernel, t: np.ndarray, weights=None, capacity: int = 64):
        self.kernel = kernel
        self.t = np.asarray(t, dtype=float).reshape(-1, 2)
        w = _weights(self.t, weights)
        self.w = np.ones(len(self.t)) if w is None else w
        self.prior = float(np.sum(self.w)) * kernel.variance
        cap = max(int(capacity), 1)
        self._x = np.empty((cap, 2))
        self._L = np.zeros((cap, cap))
        self._V = np.empty((cap, len(self.t)))
        self._red = [0.0]        # cumulative weighted reduction after each push
        self._sizes = [0]        # stack of block ends
        self.n = 0

    @property
    def x(self) -> np.ndarray:
        """The measurements on the stack (n, 2), in push order."""
        return self._x[:self.n]

    def _grow(self, need: int) -> None:
        cap = self._L.shape[0]
        if need <= cap:
            return
        new = max(need, 2 * cap)
        x, L, V = np.empty((new, 2)), np.zeros((new, new)), np.empty((new, len(self.t)))
        x[:self.n], L[:self.n, :self.n], V[:self.n] = self.x, self._L[:self.n, :self.n], self._V[:self.n]
        self._x, self._L, self._V = x, L, V

    def _block(self, xb: np.ndarray):
        """Factor rows of a block on top of the stack: ``(L21 (k, n), L22 (k, k), V2 (k, m))``."""
        k = self.kernel
        n = self.n
        c22 = k(xb, xb)
        c22[np.diag_indices_from(c22)] += k.noise_variance
        k2t = k(xb, self.t)
        if n:
            l11 = self._L[:n, :n]
            l21 = solve_triangular(l11, k(self.x, xb), lower=True, check_finite=False).T
            c22 -= l21 @ l21.T
            k2t -= l21 @ self._V[:n]
        else:
            l21 = np.zeros((len(xb), 0))
        l22 = np.linalg.cholesky(c22)
        v2 = solve_triangular(l22, k2t, lower=True, check_finite=False)
        return l21, l22, v2

    def push(self, xb: np.ndarray) -> "IncrementalTrace":
        """Append the measurements ``xb`` (k, 2) as one block."""
        xb = np.asarray(xb, dtype=float).reshape(-1, 2)
        if len(xb) == 0:
            self._sizes.append(self.n)
            self._red.append(self._red[-1])
            return self
        l21, l22, v2 = self._block(xb)
        n, kk = self.n, len(xb)
        self._grow(n + kk)
        self._x[n:n + kk] = xb
        self._L[n:n + kk, :n] = l21
        self._L[n:n + kk, n:n + kk] = l22
        self._V[n:n + kk] = v2
        self.n = n + kk
        self._sizes.append(self.n)
        self._red.append(self._red[-1] + float(np.sum(v2 * v2, axis=0) @ self.w))
        return self

    def pop(self) -> "IncrementalTrace":
        """Remove the last pushed block."""
        if len(self._sizes) == 1:
            raise IndexError("pop from an empty IncrementalTrace")
        self._sizes.pop()
        self._red.pop()
        self.n = self._sizes[-1]
        return self

    def trace(self) -> float:
        """Weighted posterior trace given the measurements on the stack."""
        return self.prior - self._red[-1]

    def trace_with(self, xb: np.ndarray) -> float:
        """Weighted posterior trace if ``xb`` (k, 2) were pushed (the stack is unchanged)."""
        xb = np.asarray(xb, dtype=float).reshape(-1, 2)
        if len(xb) == 0:
            return self.trace()
        _, _, v2 = self._block(xb)
        return self.prior - self._red[-1] - float(np.sum(v2 * v2, axis=0) @ self.w)

    def variances(self) -> np.ndarray:
        """Posterior variances (m,) at the test points (unweighted)."""
        v = self._V[:self.n]
        return self.kernel.variance - np.sum(v * v, axis=0)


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
    n_restarts: int,
    seed: int,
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
