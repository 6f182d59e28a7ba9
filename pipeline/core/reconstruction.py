"""The one reconstruction: simulated cruises and the map a route's measurements give.

Every stage that reports an RMSE, a weighted RMSE or an error map calls this
module; there is one rule for each ingredient:

* **truth sampler** (:func:`bilinear_water`): the truth field on the planning
  grid, bilinear between the four surrounding cell centres over water cells
  only (land weights zero, the rest renormalised; a point with no water
  neighbour takes the nearest water cell);
* **noise model** (:func:`cruise_noise`): independent Gaussian noise of the
  kernel's noise variance, drawn from ``numpy.random.default_rng(seed)``; the
  ``i``-th measurement of a cruise always gets the ``i``-th draw of its seed, so
  two routes sailed with the same seed share their noise (common random
  numbers for paired comparisons). Values are not clipped to [0, 1]: a noisy
  sensor reading may fall just outside;
* **weighting** (:meth:`MapSetup.from_fields`): the importance ``I`` on the
  water cells, normalised to ``I~ = I / sum I`` (cells where it is not finite
  count as zero);
* **prior-mean rule**: a constant prior mean, the mean concentration of the
  ocean cells the GP hyperparameters were fitted on (``gp_prior_mean`` in the
  Arctic scenario's ``meta``, ``field_mean`` of the GP fit); the GP then gives
  the posterior mean and variance over every water cell of the grid.

Per route and cruise (:func:`repeated_cruises`):

* ``weighted_rmse``: ``sqrt(sum_j I~_j (mu_j - f_j)^2)`` over the water cells
  (the paper's importance-weighted RMSE);
* ``rmse_test_points`` and ``rmse_grid``: plain RMSE at the test points and
  over all water cells;

and per route (independent of the noise draw): ``expected_weighted_rmse``
``sqrt(sum_j I~_j var_post(x_j))`` (the GP's own expectation of the squared
weighted error), ``prior_weighted_rmse`` (the prior mean alone) and the
posterior trace at the test points. Repeated cruises share one posterior
solve: the posterior mean is linear in the measured values,
``mu = m0 + A (y - m0)`` with ``A = K_gX (K_XX + s_eps^2 I)^-1`` (g, n), so ``c``
cruises cost one factorisation and a (c, n) x (n, g) product.

Where the error is (:func:`error_split`, :func:`untouchable_error_bound`): the
weighted squared error of a map split into cells within a radius (two kernel
length scales) of the route's stations and beyond, and a lower bound on the
part of the prior map's weighted squared error that no route of length ``B``
can bring within that radius of a station. :func:`greedy_stations` places the
same number of stations anywhere, with no route joining them, greedily for
the GP's expected weighted error: a reference for what a route could hope for.

Everything is in field units (sea-ice fraction) and planning units.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import cho_factor, cho_solve

from .gp import SEKernel, posterior_trace

__all__ = ["GridField", "MapSetup", "bilinear_water", "cruise_noise", "simulate_measurements", "reconstruct",
           "Reconstruction", "CruiseErrors", "repeated_cruises", "error_split", "untouchable_error_bound",
           "greedy_stations", "NEAR_LENGTHSCALES"]

#: A water cell within this many kernel length scales of a station counts as "seen" (error split).
NEAR_LENGTHSCALES = 2.0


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

    @property
    def cell_area(self) -> float:
        """Area of one grid cell (planning units^2)."""
        return float(np.mean(np.diff(self.x)) * np.mean(np.diff(self.y)))

    def to_grid(self, values: np.ndarray) -> np.ndarray:
        """Scatter per-water-cell ``values`` (g,) back onto the grid (ny, nx), NaN on land."""
        out = np.full(self.values.shape, np.nan)
        out[self.water] = values
        return out


def bilinear_water(field: GridField, pts: np.ndarray) -> np.ndarray:
    """The truth sampler: bilinear interpolation (n,) of ``field`` at ``pts`` (n, 2) over water cells.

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


def cruise_noise(n: int, noise_variance: float, seed: int) -> np.ndarray:
    """The noise model: ``n`` draws (n,) of N(0, ``noise_variance``) from ``default_rng(seed)``.

    The draws of one seed are a fixed sequence: a cruise with more measurements
    extends it, so two routes sailed with the same seed share their noise.
    """
    return np.random.default_rng(int(seed)).normal(0.0, np.sqrt(float(noise_variance)), size=int(n))


def simulate_measurements(field: GridField, measurements: np.ndarray, noise_variance: float,
                          seed: int) -> np.ndarray:
    """One simulated cruise: the truth at ``measurements`` (n, 2) plus :func:`cruise_noise`."""
    truth = bilinear_water(field, measurements)
    return truth + cruise_noise(len(truth), noise_variance, seed)


@dataclass(frozen=True)
class MapSetup:
    """What a reconstruction is scored against: the truth on the grid, the normalised
    importance weights of its water cells and the constant prior mean.

    ``xy`` (g, 2) and ``truth_values`` (g,) are the water cells; ``weights`` (g,)
    sum to one.
    """

    truth: GridField
    xy: np.ndarray
    truth_values: np.ndarray
    weights: np.ndarray
    prior_mean: float

    @classmethod
    def from_fields(cls, truth: GridField, importance: np.ndarray, prior_mean: float) -> "MapSetup":
        """``importance`` (ny, nx) on the truth grid; its water cells are normalised to sum to one."""
        xy, f = truth.water_points()
        imp = np.asarray(importance, float)[truth.water]
        imp = np.where(np.isfinite(imp) & (imp > 0), imp, 0.0)
        if imp.sum() <= 0:
            raise ValueError("the importance field has no positive weight on water cells")
        return cls(truth, xy, f, imp / imp.sum(), float(prior_mean))

    @property
    def prior_weighted_rmse(self) -> float:
        """Weighted RMSE of the prior mean alone (no measurement)."""
        return float(np.sqrt(np.sum(self.weights * (self.prior_mean - self.truth_values) ** 2)))


@dataclass
class Reconstruction:
    """The map of one cruise: posterior mean and variance (g,) on the water cells, and scalars."""

    setup: MapSetup
    mean: np.ndarray
    var: np.ndarray
    metrics: dict

    @property
    def weighted_sq_error(self) -> np.ndarray:
        """Per-cell contribution ``I~ (mu - f)^2`` (g,) to the squared weighted RMSE."""
        return self.setup.weights * (self.mean - self.setup.truth_values) ** 2

    def to_grid(self, values: np.ndarray) -> np.ndarray:
        """Per-water-cell ``values`` (g,) on the grid (ny, nx), NaN on land."""
        return self.setup.truth.to_grid(values)


def _smoother(kernel: SEKernel, x: np.ndarray, targets: np.ndarray):
    """``(A (q, n), var (q,))``: posterior-mean weights and variance at ``targets`` given ``x``."""
    kxx = kernel(x, x) + kernel.noise_variance * np.eye(len(x))
    c = cho_factor(kxx, lower=True, check_finite=False)
    kxt = kernel(x, targets)
    a = cho_solve(c, kxt, check_finite=False)              # (n, q)
    var = np.maximum(kernel.variance - np.sum(kxt * a, axis=0), 0.0)
    return a.T, var


def reconstruct(setup: MapSetup, kernel: SEKernel, measurements: np.ndarray, values: np.ndarray,
                test_points: np.ndarray | None = None) -> Reconstruction:
    """The GP map from ``values`` (n,) measured at ``measurements`` (n, 2).

    ``metrics`` holds ``weighted_rmse``, ``rmse_grid``, ``expected_weighted_rmse``,
    ``prior_weighted_rmse`` and, with ``test_points`` (m, 2), ``rmse_test_points``.
    """
    x = np.asarray(measurements, float).reshape(-1, 2)
    y = np.asarray(values, float).reshape(-1)
    m0 = setup.prior_mean
    if len(x):
        a, var = _smoother(kernel, x, setup.xy)
        mean = m0 + a @ (y - m0)
    else:
        mean, var = np.full(len(setup.xy), m0), np.full(len(setup.xy), kernel.variance)
    err = mean - setup.truth_values
    metrics = {"weighted_rmse": float(np.sqrt(np.sum(setup.weights * err ** 2))),
               "rmse_grid": float(np.sqrt(np.mean(err ** 2))),
               "expected_weighted_rmse": float(np.sqrt(np.sum(setup.weights * var))),
               "prior_weighted_rmse": setup.prior_weighted_rmse}
    if test_points is not None:
        tp = np.asarray(test_points, float).reshape(-1, 2)
        f_tp = bilinear_water(setup.truth, tp)
        mu_tp = m0 + (_smoother(kernel, x, tp)[0] @ (y - m0) if len(x) else 0.0)
        metrics["rmse_test_points"] = float(np.sqrt(np.mean((mu_tp - f_tp) ** 2)))
    return Reconstruction(setup, mean, var, metrics)


@dataclass
class CruiseErrors:
    """Errors of one route over repeated simulated cruises (one entry per noise seed)."""

    seeds: np.ndarray                 # (c,)
    weighted_rmse: np.ndarray         # (c,)
    rmse_test_points: np.ndarray      # (c,)
    rmse_grid: np.ndarray             # (c,)
    expected_weighted_rmse: float
    prior_weighted_rmse: float
    posterior_trace: float
    n_measurements: int
    first: Reconstruction             # the map of the first seed (figures, NetCDF, error split)

    def summary(self) -> dict:
        """Means over the cruises plus the noise-independent scalars (JSON-ready)."""
        return {"weighted_rmse": float(np.mean(self.weighted_rmse)),
                "weighted_rmse_sd": float(np.std(self.weighted_rmse, ddof=1)) if len(self.seeds) > 1 else 0.0,
                "rmse_test_points": float(np.mean(self.rmse_test_points)),
                "rmse_grid": float(np.mean(self.rmse_grid)),
                "expected_weighted_rmse": self.expected_weighted_rmse,
                "prior_weighted_rmse": self.prior_weighted_rmse,
                "posterior_trace_test_points": self.posterior_trace,
                "n_measurements": self.n_measurements,
                "n_cruises": int(len(self.seeds))}


def repeated_cruises(setup: MapSetup, kernel: SEKernel, measurements: np.ndarray, test_points: np.ndarray,
                     seeds) -> CruiseErrors:
    """Sail the route's ``measurements`` (n, 2) once per noise seed and score every map.

    The truth at the stations is sampled once (:func:`bilinear_water`); cruise
    ``s`` adds :func:`cruise_noise` of seed ``s``. One factorisation serves all
    cruises (see the module docstring).
    """
    x = np.asarray(measurements, float).reshape(-1, 2)
    tp = np.asarray(test_points, float).reshape(-1, 2)
    seeds = np.asarray(list(seeds), dtype=int)
    if len(seeds) == 0:
        raise ValueError("repeated_cruises needs at least one seed")
    f_x = bilinear_water(setup.truth, x)
    m0 = setup.prior_mean
    y = f_x[None, :] + np.stack([cruise_noise(len(x), kernel.noise_variance, s) for s in seeds])   # (c, n)
    a_g, var_g = _smoother(kernel, x, setup.xy)
    a_t, _ = _smoother(kernel, x, tp)
    mu_g = m0 + (y - m0) @ a_g.T                                   # (c, g)
    mu_t = m0 + (y - m0) @ a_t.T                                   # (c, m)
    err_g = mu_g - setup.truth_values[None, :]
    f_t = bilinear_water(setup.truth, tp)
    first = Reconstruction(setup, mu_g[0], var_g, {})
    errs = CruiseErrors(
        seeds=seeds,
        weighted_rmse=np.sqrt(err_g ** 2 @ setup.weights),
        rmse_test_points=np.sqrt(np.mean((mu_t - f_t[None, :]) ** 2, axis=1)),
        rmse_grid=np.sqrt(np.mean(err_g ** 2, axis=1)),
        expected_weighted_rmse=float(np.sqrt(np.sum(setup.weights * var_g))),
        prior_weighted_rmse=setup.prior_weighted_rmse,
        posterior_trace=float(posterior_trace(kernel, x, tp)),
        n_measurements=int(len(x)), first=first)
    first.metrics.update({"weighted_rmse": float(errs.weighted_rmse[0]),
                          "rmse_test_points": float(errs.rmse_test_points[0]),
                          "rmse_grid": float(errs.rmse_grid[0]),
                          "expected_weighted_rmse": errs.expected_weighted_rmse,
                          "prior_weighted_rmse": errs.prior_weighted_rmse, "noise_seed": int(seeds[0])})
    return errs


def error_split(rec: Reconstruction, measurements: np.ndarray, radius: float) -> dict:
    """Shares of the importance weight and of the weighted squared error of ``rec`` in water cells
    within ``radius`` (planning units) of a station of ``measurements`` (n, 2), and beyond."""
    from scipy.spatial import cKDTree

    far = cKDTree(np.asarray(measurements, float).reshape(-1, 2)).query(rec.setup.xy)[0] > radius
    err = rec.weighted_sq_error
    total = float(err.sum())
    return {"radius": float(radius),
            "near_weight_share": float(rec.setup.weights[~far].sum()),
            "far_weight_share": float(rec.setup.weights[far].sum()),
            "near_sq_error": float(err[~far].sum()), "far_sq_error": float(err[far].sum()),
            "far_error_share": float(err[far].sum() / total) if total > 0 else 0.0}


def untouchable_error_bound(setup: MapSetup, budget: float, radius: float, start=None, goal=None) -> dict:
    """A lower bound on the prior map's weighted squared error that no route of length ``budget``
    can bring within ``radius`` of a station.

    Every point within ``radius`` of a route of length ``B`` lies in a band of
    area at most ``2 radius B + pi radius^2`` (the route's Minkowski sum with a
    disc). So such a route can see at most ``k = ceil(area / cell_area) + perimeter``
    cells, where cells cut by the band's edge are counted whole through a
    margin of one cell width along the band's boundary (``2 (B + pi radius) /
    cell_side``); the error in the cells it cannot see is at least the total
    minus the ``k`` largest per-cell errors. With ``start``/``goal`` the
    candidates are also restricted to cells within ``radius`` of the ellipse
    ``|x - s| + |x - g| <= B`` (a route of length ``B`` never leaves it).

    Returns the bound as a share and in absolute terms, the band's area, the
    weighted water area and the share of the weight the best band could hold.
    """
    err = setup.weights * (setup.prior_mean - setup.truth_values) ** 2
    cand = np.ones(len(err), bool)
    if start is not None and goal is not None:
        s, g = np.asarray(start, float), np.asarray(goal, float)
        focal = np.linalg.norm(setup.xy - s, axis=1) + np.linalg.norm(setup.xy - g, axis=1)
        cand = focal <= budget + 2.0 * radius
    cell = setup.truth.cell_area
    side = np.sqrt(cell)
    area = 2.0 * radius * budget + np.pi * radius ** 2
    k = int(np.ceil(area / cell + 2.0 * (budget + np.pi * radius) / side))
    top = np.sort(err[cand])[::-1][:k]
    wtop = np.sort(setup.weights[cand])[::-1][:k]
    total = float(err.sum())
    reachable = float(top.sum())
    return {"budget": float(budget), "radius": float(radius), "band_area": float(area),
            "water_area": float(len(err) * cell), "max_cells_seen": k,
            "untouchable_sq_error": max(total - reachable, 0.0),
            "untouchable_share": max(total - reachable, 0.0) / total if total > 0 else 0.0,
            "max_weight_share_seen": float(min(wtop.sum(), 1.0))}


def greedy_stations(setup: MapSetup, kernel: SEKernel, counts, candidates: np.ndarray | None = None) -> dict:
    """Stations placed one at a time where they lower the GP's expected weighted squared error
    ``sum_j I~_j var_post(x_j)`` the most, with no route joining them.

    ``counts`` are the numbers of stations wanted (the greedy order is shared, so one run serves
    all); ``candidates`` (c, 2) the places a station may go (default: every water cell). Returns
    ``{n: stations (n, 2)}``. Each step picks the candidate ``k`` maximising
    ``sum_j I~_j S_jk^2 / (S_kk + s_eps^2)`` (the exact drop of the expected error for one more
    measurement) and updates the posterior covariance ``S`` between cells and candidates by a
    rank-one downdate; cost O(n (g + c) c) for g water cells.
    """
    counts = sorted({int(n) for n in counts})
    cand = setup.xy if candidates is None else np.asarray(candidates, float).reshape(-1, 2)
    w = setup.weights
    s_gc = kernel(setup.xy, cand)                      # (g, c) covariance cells x candidates
    s_cc = kernel(cand, cand)                          # (c, c)
    picked, out = [], {}
    for step in range(1, counts[-1] + 1):
        gain = (w @ (s_gc * s_gc)) / (np.diag(s_cc) + kernel.noise_variance)
        gain[picked] = -np.inf
        k = int(np.argmax(gain))
        picked.append(k)
        d = s_cc[k, k] + kernel.noise_variance
        col_c, col_g = s_cc[:, k].copy(), s_gc[:, k].copy()
        s_gc -= np.outer(col_g, col_c) / d
        s_cc -= np.outer(col_c, col_c) / d
        if step in counts:
            out[step] = cand[np.asarray(picked)].copy()
    return out
