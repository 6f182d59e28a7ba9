"""The verifier's raster check of no-go ice (optional, driven by ``scenario.meta['ice_check']``).

A scenario that carries ::

    meta:
      ice_check: {raster: PATH.nc, variable: sic, water: water, unknown: unknown,
                  limit: 0.7, unknown_is_nogo: true}

has every route checked against the concentration raster itself, not only
against the no-go polygons: the route is sampled along every polyline segment
at most ``h / 20`` apart (``h`` the grid spacing) and no sample may lie in a
water cell whose concentration is above ``limit`` (or unknown, when
``unknown_is_nogo``; a sample beyond the raster's extent counts as unknown). The
raster's ``x``/``y`` coordinates are the cell centres in planning units (a regular
grid of at least 2 x 2 cells; variables on the dimensions ``y``, ``x``, in either
order). Scenarios without ``ice_check`` are unaffected.
"""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np

from .errors import PipelineError
from .paths import project_path

__all__ = ["IceCheckError", "load_nogo_raster", "nogo_cells", "route_ice_check"]


class IceCheckError(PipelineError, ValueError):
    """The scenario's ``meta.ice_check`` is malformed or its raster cannot be read."""


def _resolve(raster: str) -> Path:
    p = Path(raster)
    if p.is_absolute() or p.is_file():
        return p
    return project_path(p)


def _grid(ds, name: str, path: str) -> np.ndarray:
    """Variable ``name`` of ``ds`` as a (ny, nx) array on the ``y``/``x`` dimensions (either order)."""
    da = ds[name]
    if set(da.dims) != {"x", "y"}:
        raise IceCheckError(f"ice raster {path}: variable {name!r} has dimensions {da.dims}; the rule is "
                            f"exactly ('y', 'x') (cell centres in planning units)")
    return da.transpose("y", "x").values


@lru_cache(maxsize=8)
def _load(path: str, mtime: float, variable: str, water: str | None, unknown: str | None):
    import xarray as xr

    try:
        with xr.open_dataset(path) as ds:
            sic = _grid(ds, variable, path).astype(float)
            xs, ys = ds["x"].values.astype(float).reshape(-1), ds["y"].values.astype(float).reshape(-1)
            w = _grid(ds, water, path).astype(bool) if water and water in ds else np.isfinite(sic)
            u = _grid(ds, unknown, path).astype(bool) if unknown and unknown in ds else np.zeros(sic.shape, bool)
    except IceCheckError:
        raise
    except (OSError, KeyError, ValueError) as exc:
        raise IceCheckError(f"ice raster {path}: cannot read {variable!r} with x/y coordinates ({exc})") from None
    for axis, c in (("x", xs), ("y", ys)):
        d = np.diff(c)
        if len(c) < 2 or not np.all(np.isfinite(c)) or not (np.all(d > 0) or np.all(d < 0)):
            raise IceCheckError(f"ice raster {path}: coordinate {axis!r} has {len(c)} values; the rule is at least "
                                f"2 finite cell centres in increasing or decreasing order")
    return xs, ys, sic, w, u


def load_nogo_raster(spec: dict):
    """``(xs, ys, sic, water, unknown)`` of the raster named in an ``ice_check`` mapping."""
    if not isinstance(spec, dict) or "raster" not in spec or "limit" not in spec:
        raise IceCheckError("scenario meta.ice_check must be a mapping with 'raster' and 'limit'")
    from .io import InputFileError, check_input_file

    p = _resolve(str(spec["raster"]))
    if not p.exists():
        raise IceCheckError(f"ice raster {p} named by the scenario's meta.ice_check not found")
    try:
        check_input_file(p, "ice raster (meta.ice_check.raster)", max_bytes=None)
    except InputFileError as exc:
        raise IceCheckError(str(exc)) from None
    return _load(str(p), p.stat().st_mtime, str(spec.get("variable", "sic")), spec.get("water"),
                 spec.get("unknown"))


def nogo_cells(sic, water, unknown, limit: float, unknown_is_nogo: bool) -> np.ndarray:
    """(ny, nx) bool: water cells above ``limit`` (and unknown ones if ``unknown_is_nogo``)."""
    with np.errstate(invalid="ignore"):
        bad = water & (sic > limit)
    if unknown_is_nogo:
        bad |= water & (unknown | ~np.isfinite(sic))
    return bad


def route_ice_check(spec: dict, path: np.ndarray) -> dict:
    """The ``ice`` check of :func:`pipeline.core.evaluation.verify_route` for polyline ``path`` (k, 2)."""
    xs, ys, sic, water, unknown = load_nogo_raster(spec)
    limit = float(spec["limit"])
    bad = nogo_cells(sic, water, unknown, limit, bool(spec.get("unknown_is_nogo", True)))
    hx, hy = float(xs[1] - xs[0]), float(ys[1] - ys[0])
    step = min(abs(hx), abs(hy)) / 20.0
    path = np.asarray(path, float).reshape(-1, 2)
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    pts = [path[:1]]
    for a, b, L in zip(path[:-1], path[1:], seg):
        n = max(1, int(np.ceil(L / step)))
        t = np.arange(1, n + 1)[:, None] / n
        pts.append(a + t * (b - a))
    p = np.vstack(pts)
    fx = (p[:, 0] - (xs[0] - hx / 2)) / hx          # position in cells; the raster spans [0, n)
    fy = (p[:, 1] - (ys[0] - hy / 2)) / hy
    eps = 1e-6                                        # a point on the raster's outer edge is in its last cell
    inside = (fx > -eps) & (fx < len(xs) + eps) & (fy > -eps) & (fy < len(ys) + eps)
    ix = np.clip(np.floor(fx), 0, len(xs) - 1).astype(int)
    iy = np.clip(np.floor(fy), 0, len(ys) - 1).astype(int)
    unknown_is_nogo = bool(spec.get("unknown_is_nogo", True))
    hit = np.zeros(len(p), bool)
    hit[inside] = bad[iy[inside], ix[inside]]
    # beyond the raster the ice is unknown: no-go when unknown ice is (the raster does not cover the route)
    if unknown_is_nogo:
        hit |= ~inside
    vals = np.where(water, sic, np.nan)[iy[inside], ix[inside]]
    out = {"ok": bool(not hit.any()), "limit": limit, "n_samples": int(len(p)), "n_samples_in_nogo": int(hit.sum()),
           "n_samples_outside_raster": int((~inside).sum()),
           "max_concentration_on_route": float(np.nanmax(vals)) if np.isfinite(vals).any() else None}
    if hit.any():
        k = int(np.flatnonzero(hit)[0])
        out["first_nogo_point"] = p[k].tolist()
        out["first_nogo_cell"] = [int(iy[k]), int(ix[k])]
        out["first_nogo_concentration"] = float(sic[iy[k], ix[k]]) if inside[k] else None
    return out
