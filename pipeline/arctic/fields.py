"""Fields on the Arctic planning grid (pure): the truth sea-ice field, the GP fit by
marginal likelihood, the importance field and the test points drawn from it."""
from __future__ import annotations

import time

import numpy as np
import shapely

from .frame import PlanningFrame
from .params import ArcticError, ImportanceParams
from .roadmap import land_union

__all__ = ["build_truth", "build_gp_fit", "build_importance", "draw_test_points", "source_points",
           "objective_nodes", "MAX_BEYOND_DATA_SHARE", "BEYOND_DATA_DIAGONALS"]

#: Largest share of the domain's water cells that the truth may fill from beyond the sea-ice data
#: (the real files of the default cases need at most 2.0 %: summer and winter 0, april 81 of 4001 cells).
MAX_BEYOND_DATA_SHARE = 0.25

#: A water cell farther than this many source-cell diagonals from the nearest valid source cell
#: lies beyond the data (inside a swath gap) even where linear interpolation reaches it.
BEYOND_DATA_DIAGONALS = 2.0

#: Smallest standard deviation of the concentration over the region's ocean cells that the GP is
#: fitted to (a constant field has no length scale; the default cases have 0.06 to 0.37).
MIN_FIELD_STD = 1e-3

#: Source cells farther than this (planning units) outside the domain rectangle are not used.
_PAD = 2.0


def source_points(field, frame: PlanningFrame):
    """Valid source cells as planning-unit points (n, 2) and values (n,)."""
    sic = np.asarray(field["sic"].values, float)
    lat = np.asarray(field["lat"].values, float)
    lon = np.asarray(field["lon"].values, float)
    ok = np.isfinite(sic) & np.isfinite(lat) & np.isfinite(lon)
    x, y = frame.to_plan(lon[ok], lat[ok])
    return np.column_stack([x, y]), sic[ok]


def _near_domain(x: np.ndarray, y: np.ndarray, frame: PlanningFrame) -> np.ndarray:
    """Whether planning-unit points lie within :data:`_PAD` of the domain rectangle."""
    x0, y0, x1, y1 = frame.rect
    return (x > x0 - _PAD) & (x < x1 + _PAD) & (y > y0 - _PAD) & (y < y1 + _PAD)


def _axis_step(px: np.ndarray, py: np.ndarray, near: np.ndarray, axis: int) -> float:
    """Median distance between neighbouring cells along ``axis`` of a 2-D grid, over pairs
    that are both ``near``; 0 when there is none."""
    d = np.hypot(np.diff(px, axis=axis), np.diff(py, axis=axis))
    pair = near[:-1, :] & near[1:, :] if axis == 0 else near[:, :-1] & near[:, 1:]
    d = d[pair & np.isfinite(d)]
    return float(np.median(d)) if d.size else 0.0


def _cell_diagonal(field, frame: PlanningFrame) -> float:
    """Typical diagonal of a source-grid cell near the planning domain, in planning units.

    From the median spacing along both axes of the (y, x) grid (valid cells or not), over
    cells near the domain (:func:`_near_domain`); ``inf`` when there are none.
    """
    lat = np.asarray(field["lat"].values, float)
    lon = np.asarray(field["lon"].values, float)
    px, py = (np.asarray(c, float).reshape(lat.shape) for c in frame.to_plan(lon.ravel(), lat.ravel()))
    near = _near_domain(px, py, frame)
    diagonal = float(np.hypot(_axis_step(px, py, near, 0), _axis_step(px, py, near, 1)))
    return diagonal if diagonal > 0 else float("inf")


def _check_coverage(field, beyond: np.ndarray, water: np.ndarray) -> None:
    """:class:`~pipeline.arctic.params.ArcticError` when more than :data:`MAX_BEYOND_DATA_SHARE` of the ``water`` cells lie
    ``beyond`` the sea-ice data (outside its valid cells, or farther than
    :data:`BEYOND_DATA_DIAGONALS` source-cell diagonals from one): the truth there would be made up."""
    n, total = int(beyond.sum()), int(water.sum())
    if total and n > MAX_BEYOND_DATA_SHARE * total:
        raise ArcticError(
            f"sea-ice input {field.attrs.get('source') or '(unnamed field)'}: {n} of the {total} water cells "
            f"of the planning domain ({n / total:.1%}) lie beyond its valid data (outside it, or more than "
            f"{BEYOND_DATA_DIAGONALS:g} source-cell diagonals from the nearest valid cell) and would be "
            f"filled in; at most {MAX_BEYOND_DATA_SHARE:.0%} may be (the file covers only part of the "
            "domain or has a large data gap)")


def build_truth(field, frame: PlanningFrame, pieces: list[np.ndarray], reachable=None) -> dict:
    """Regrid the normalised field onto the planning grid (pure).

    Linear interpolation (Delaunay) of the valid source cells, then
    nearest-valid fill for water cells the interpolation leaves empty (coast
    and land cells of the source grid). Land (inside the pieces) is NaN.
    A field that leaves more than :data:`MAX_BEYOND_DATA_SHARE` of the water
    cells beyond its data (filled by nearest neighbour, or farther than
    :data:`BEYOND_DATA_DIAGONALS` source-cell diagonals from a valid one) is an
    :class:`~pipeline.arctic.params.ArcticError`.
    Returns a dict of arrays: ``xs`` (nx,), ``ys`` (ny,), ``sic`` (ny, nx),
    ``water`` / ``reachable`` (ny, nx) bool and ``info``.
    """
    from scipy.interpolate import LinearNDInterpolator
    from scipy.spatial import cKDTree

    pts, vals = source_points(field, frame)
    near = _near_domain(pts[:, 0], pts[:, 1], frame)
    pts, vals = pts[near], vals[near]
    land = land_union(pieces)
    inside = shapely.contains_xy(shapely.box(*frame.rect), pts[:, 0], pts[:, 1])
    if not np.any(inside & ~shapely.contains_xy(land, pts[:, 0], pts[:, 1])):
        raise ArcticError("no valid (unmasked) sea-ice cell lies in the water of the planning domain")
    xs, ys = frame.grid()
    gx, gy = np.meshgrid(xs, ys)
    water = ~shapely.contains_xy(land, gx, gy)
    reach = shapely.contains_xy(reachable, gx, gy) if reachable is not None else water.copy()
    sic = np.full(gx.shape, np.nan)
    if len(pts) >= 3:
        from scipy.spatial import QhullError

        try:
            sic[water] = LinearNDInterpolator(pts, vals)(gx[water], gy[water])
        except QhullError:              # the valid cells lie on one line: nothing to interpolate,
            pass                        # so every water cell lies beyond the data (refused below)
    empty = water & ~np.isfinite(sic)
    dist, j = cKDTree(pts).query(np.column_stack([gx[water], gy[water]]))
    far = np.zeros_like(water)
    far[water] = dist > BEYOND_DATA_DIAGONALS * _cell_diagonal(field, frame)
    _check_coverage(field, empty | far, water)
    sic[empty] = vals[j[empty[water]]]
    sic = np.clip(sic, 0.0, 1.0)
    info = {"n_source_cells": int(len(pts)), "n_water_cells": int(water.sum()),
            "n_nearest_filled": int(empty.sum()), "mean": float(np.nanmean(sic[water]))}
    return {"xs": xs, "ys": ys, "sic": sic, "water": water, "reachable": reach, "info": info}


def build_gp_fit(field, frame: PlanningFrame, pieces: list[np.ndarray], n_points: int, n_restarts: int,
                 seed: int) -> dict:
    """Fit the SE kernel by marginal likelihood on a seeded subsample of ocean cells.

    Ocean cells: valid source cells inside the lat/lon region and outside the
    land pieces, in planning units. Returns a JSON-ready dict.
    """
    from ..core.gp import fit_hyperparameters

    pts, vals = source_points(field, frame)
    region = shapely.intersection(frame.region_polygon(), shapely.box(*frame.rect))
    ok = shapely.contains_xy(region, pts[:, 0], pts[:, 1]) & ~shapely.contains_xy(land_union(pieces), pts[:, 0], pts[:, 1])
    pts, vals = pts[ok], vals[ok]
    if len(pts) < 10:
        raise ArcticError(f"only {len(pts)} valid ocean cells in the region; cannot fit the GP (all masked?)")
    if n_points < 10:
        raise ArcticError(f"arctic.gp.n_points must be >= 10, got {n_points}")
    spread = float(np.std(vals))
    if spread < MIN_FIELD_STD:
        raise ArcticError(
            f"sea-ice input {field.attrs.get('source') or '(unnamed field)'}: the concentration is constant over "
            f"the {len(pts)} ocean cells of the region (mean {float(np.mean(vals)):.3f}, standard deviation "
            f"{spread:.2g}); a GP cannot be fitted to it and no route would learn anything (the rule is a "
            f"standard deviation of at least {MIN_FIELD_STD:g})")
    rng = np.random.default_rng(seed)
    idx = np.sort(rng.choice(len(pts), size=min(n_points, len(pts)), replace=False))
    t0 = time.perf_counter()
    kernel, info = fit_hyperparameters(pts[idx], vals[idx], n_restarts=n_restarts, seed=seed)
    secs = time.perf_counter() - t0
    return {
        "lengthscale": kernel.lengthscale,
        "variance": kernel.variance,
        "noise_variance": kernel.noise_variance,
        "lengthscale_km": kernel.lengthscale * frame.scale / 1000.0,
        "log_marginal_likelihood": info["log_marginal_likelihood"],
        "field_mean": info["mean"],
        "n_points": info["n_points"],
        "n_ocean_cells": int(len(pts)),
        "n_restarts": int(n_restarts),
        "seed": int(seed),
        "fit_seconds": round(secs, 2),
        "paper": {"lengthscale": 1.8, "variance": 0.1, "noise_variance": 0.01},
    }


def _gaussian_bumps(frame: PlanningFrame, gx, gy, points: list, floor: float) -> np.ndarray:
    """``floor + sum_k w_k exp(-d_k^2 / (2 r_k^2))`` on the grid; ``d``, ``r`` in km."""
    out = np.full(gx.shape, float(floor))
    for i, p in enumerate(points):
        try:
            _name, lat, lon, r_km, w = p
            lat, lon, r_km, w = float(lat), float(lon), float(r_km), float(w)
        except (TypeError, ValueError):
            raise ArcticError(f"arctic.importance.points[{i}] must be [name, lat, lon, radius_km, weight], got {p!r}") from None
        if r_km <= 0 or w < 0:
            raise ArcticError(f"arctic.importance.points[{i}] needs radius_km > 0 and weight >= 0")
        cx, cy = frame.to_plan([lon], [lat])
        d_km = np.hypot(gx - cx[0], gy - cy[0]) * frame.scale / 1000.0
        out += w * np.exp(-0.5 * (d_km / r_km) ** 2)
    return out


def build_importance(frame: PlanningFrame, free: np.ndarray, ip: ImportanceParams, raster=None) -> dict:
    """Importance field I on the planning grid and its density over ``free`` (ny, nx) cells.

    ``raster`` (optional xarray Dataset with lat/lon coordinates) is
    interpolated linearly (0 outside); else Gaussian bumps from
    ``ip.points`` plus ``ip.floor``. The density integrates to 1 over
    free space (units: 1 / planning unit^2). Returns ``importance``,
    ``density`` (NaN outside free space), ``xs``, ``ys``.
    """
    xs, ys = frame.grid()
    gx, gy = np.meshgrid(xs, ys)
    if raster is not None:
        from scipy.interpolate import LinearNDInterpolator

        var = ip.variable or next(iter(raster.data_vars))
        if var not in raster.data_vars:
            raise ArcticError(f"importance raster has no variable {var!r}")
        latn = next((n for n in ("lat", "latitude") if n in raster.variables), None)
        lonn = next((n for n in ("lon", "longitude") if n in raster.variables), None)
        if latn is None or lonn is None:
            raise ArcticError("importance raster needs lat/lon (or latitude/longitude) coordinates")
        val = np.asarray(raster[var].values, float)
        lat, lon = np.asarray(raster[latn].values, float), np.asarray(raster[lonn].values, float)
        if lat.ndim == 1 and lon.ndim == 1 and val.shape == (lat.size, lon.size):
            lon, lat = np.meshgrid(lon, lat)
        if lat.shape != val.shape:
            raise ArcticError(f"importance raster {var!r} shape {val.shape} does not match its lat/lon {lat.shape}")
        ok = np.isfinite(val) & np.isfinite(lat) & np.isfinite(lon)
        where = f"importance raster {ip.raster} (arctic.importance.raster), variable {var!r}"
        if ok.sum() < 3:
            raise ArcticError(f"{where}: {int(ok.sum())} valid cells; the rule is at least 3 cells with finite "
                              f"values and coordinates, not all on one line")
        px, py = frame.to_plan(lon[ok], lat[ok])
        from scipy.spatial import QhullError

        try:
            interp = LinearNDInterpolator(np.column_stack([px, py]), val[ok], fill_value=0.0)
        except QhullError:
            raise ArcticError(f"{where}: its {int(ok.sum())} valid cells lie on one line; the rule is cells "
                              f"spanning an area") from None
        imp = interp(gx, gy)
        source = "raster"
    else:
        imp = _gaussian_bumps(frame, gx, gy, ip.points, ip.floor)
        source = "bumps"
    imp = np.where(np.isfinite(imp), np.maximum(imp, 0.0), 0.0)
    cell = frame.grid_spacing ** 2
    total = float(imp[free].sum() * cell)
    if not total > 0:
        raise ArcticError("the importance field is zero over all free space")
    density = np.where(free, imp / total, np.nan)
    return {"xs": xs, "ys": ys, "importance": imp, "density": density, "source": source}


def draw_test_points(density: np.ndarray, xs: np.ndarray, ys: np.ndarray, h: float, free_geom,
                     m: int, seed: int) -> np.ndarray:
    """``m`` seeded points (m, 2) with probability proportional to ``density``, inside ``free_geom``.

    A cell is drawn from the density, a point uniformly within it; points
    outside ``free_geom`` (coastal partial cells) are redrawn.
    """
    rng = np.random.default_rng(seed)
    w = np.nan_to_num(density, nan=0.0).ravel()
    if w.sum() <= 0:
        raise ArcticError("test-point density is zero everywhere")
    p = w / w.sum()
    gx, gy = np.meshgrid(xs, ys)
    cx, cy = gx.ravel(), gy.ravel()
    out = []
    for _ in range(1000):
        k = rng.choice(len(p), size=m, p=p)
        cand = np.column_stack([cx[k], cy[k]]) + rng.uniform(-0.5, 0.5, (m, 2)) * h
        cand = cand[shapely.contains_xy(free_geom, cand[:, 0], cand[:, 1])]
        out.extend(cand.tolist())
        if len(out) >= m:
            return np.array(out[:m])
    raise ArcticError("could not draw test points in free space")


def objective_nodes(xy: np.ndarray, weights: np.ndarray, n_nodes: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Quadrature nodes of an importance-weighted sum over grid cells (pure).

    ``xy`` (g, 2) are the cell centres, ``weights`` (g,) their non-negative
    importance. The cells are grouped into ``n_nodes`` clusters by weighted
    k-means (scikit-learn, seeded); returns the clusters' weighted centroids
    (k, 2) and their weights (k,), normalised to a mean of one (so an objective
    ``sum_j w_j v(node_j)`` has the size of a trace over ``k`` points and
    ``sum_j w_j v(node_j) / k`` approximates ``sum_cells I~ v(cell)``). Empty
    or zero-weight clusters are dropped, so ``k <= n_nodes``.
    """
    from sklearn.cluster import KMeans

    xy = np.asarray(xy, float).reshape(-1, 2)
    w = np.asarray(weights, float).reshape(-1)
    keep = np.isfinite(w) & (w > 0)
    xy, w = xy[keep], w[keep]
    if len(xy) == 0:
        raise ArcticError("the importance field is zero on every water cell; no objective nodes")
    k = int(min(n_nodes, len(xy)))
    km = KMeans(n_clusters=k, n_init=3, random_state=int(seed)).fit(xy, sample_weight=w)
    mass = np.bincount(km.labels_, weights=w, minlength=k)
    cx = np.bincount(km.labels_, weights=w * xy[:, 0], minlength=k)
    cy = np.bincount(km.labels_, weights=w * xy[:, 1], minlength=k)
    ok = np.flatnonzero(mass > 0)
    centroid = np.column_stack([cx[ok] / mass[ok], cy[ok] / mass[ok]])
    # the member cell nearest each weighted centroid (a centroid may fall on land)
    nodes = np.empty_like(centroid)
    for i, c in enumerate(ok):
        members = xy[km.labels_ == c]
        nodes[i] = members[np.argmin(np.sum((members - centroid[i]) ** 2, axis=1))]
    wn = mass[ok] / mass[ok].sum() * len(ok)
    return nodes, wn
