"""No-go sea ice as convex obstacles (pure).

From the sea-ice concentration on the planning grid (``truth.nc``, the ingested
field of the planning date) and the vessel's limit:

1. :func:`nogo_mask`: water cells whose concentration is above the limit, and
   (optionally) cells of unknown concentration (pole hole, missing data:
   :func:`unknown_cells` reads the source flags), are no-go;
2. :func:`ice_region`: the union of those cells' squares, buffered by the
   safety distance;
3. :func:`build_ice_pieces`: that region conservatively simplified (it still
   contains every no-go cell and its buffer) and split into convex pieces by the
   same decomposition the coastline uses
   (:func:`pipeline.arctic.coastline.convex_decomposition`).

The pieces are merged with the land pieces (they may overlap them), and the
roadmap is built on the water that remains.
"""
from __future__ import annotations

import numpy as np
import shapely

from ..core.ice_check import nogo_cells
from .coastline import _polygonal, check_decomposition, convex_decomposition, simplify_conservative
from .params import ArcticError

__all__ = ["UNKNOWN_CODES", "IceError", "unknown_cells", "nogo_mask", "ice_region", "build_ice_pieces", "check_endpoints_free"]

#: source mask codes meaning "concentration unknown" (:mod:`pipeline.arctic.ingest` flag_meanings).
UNKNOWN_CODES = (4, 5)    # pole_hole, missing


class IceError(ArcticError):
    """No-go ice makes the problem unanswerable (start/goal in ice, no water path)."""


def unknown_cells(field, frame, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """(ny, nx) bool: planning cells whose nearest source cell is flagged unknown
    (pole hole or missing data; codes :data:`UNKNOWN_CODES` of ``field['mask']``)."""
    from scipy.spatial import cKDTree

    gx, gy = np.meshgrid(xs, ys)
    if "mask" not in field:
        return np.zeros(gx.shape, bool)
    code = np.asarray(field["mask"].values).ravel()
    lat = np.asarray(field["lat"].values, float).ravel()
    lon = np.asarray(field["lon"].values, float).ravel()
    ok = np.isfinite(lat) & np.isfinite(lon)
    x, y = frame.to_plan(lon[ok], lat[ok])
    x0, y0, x1, y1 = frame.rect
    near = (x > x0 - 2) & (x < x1 + 2) & (y > y0 - 2) & (y < y1 + 2)
    if not near.any():
        return np.zeros(gx.shape, bool)
    pts = np.column_stack([x[near], y[near]])
    _, j = cKDTree(pts).query(np.column_stack([gx.ravel(), gy.ravel()]))
    return np.isin(code[ok][near][j], UNKNOWN_CODES).reshape(gx.shape)


def nogo_mask(sic: np.ndarray, water: np.ndarray, limit: float, unknown: np.ndarray | None,
              unknown_is_nogo: bool) -> np.ndarray:
    """(ny, nx) bool: water cells above ``limit``, plus unknown cells if ``unknown_is_nogo``
    (the verifier's rule, :func:`pipeline.core.ice_check.nogo_cells`).

    A water cell whose concentration is NaN counts as unknown."""
    sic = np.asarray(sic, float)
    water = np.asarray(water, bool)
    unk = np.zeros(water.shape, bool) if unknown is None else np.asarray(unknown, bool)
    return nogo_cells(sic, water, unk, limit, unknown_is_nogo)


def ice_region(mask: np.ndarray, xs: np.ndarray, ys: np.ndarray, h: float, buffer: float):
    """Union of the no-go cells' squares (side ``h``) buffered by at least ``buffer`` (planning units)
    everywhere (the buffer's polygonal corners circumscribe the round ones)."""
    iy, ix = np.nonzero(mask)
    if len(ix) == 0:
        return shapely.MultiPolygon()
    boxes = shapely.box(xs[ix] - h / 2, ys[iy] - h / 2, xs[ix] + h / 2, ys[iy] + h / 2)
    region = shapely.union_all(boxes)
    if buffer > 0:
        # the polygonal arcs of a buffer lie inside the true circle; enlarge so they circumscribe it
        q = 4
        region = region.buffer(buffer / np.cos(np.pi / (4 * q)), quad_segs=q)
    return _polygonal(shapely.make_valid(region))


def build_ice_pieces(mask: np.ndarray, xs: np.ndarray, ys: np.ndarray, h: float, buffer: float,
                     simplify_tol: float, rect, buffer_factors, land_pieces=()) -> tuple[list[np.ndarray], dict]:
    """Convex no-go ice pieces (CCW (k, 2) arrays) and a report.

    The buffered no-go region is simplified conservatively (the result contains
    it) and decomposed into convex pieces; the report has the piece count, the
    closed water area (no-go region minus land, planning units^2 and km^2) and
    the decomposition checks.
    """
    region = ice_region(mask, xs, ys, h, buffer)
    rep = {"n_nogo_cells": int(np.count_nonzero(mask)), "buffer": float(buffer)}
    if region.is_empty:
        return [], {**rep, "piece_count": 0, "closed_area": 0.0, "closed_area_km2": 0.0}
    simplified, sinfo = simplify_conservative(region, simplify_tol, rect, tuple(buffer_factors))
    pieces = convex_decomposition(simplified)
    check = check_decomposition(pieces, simplified, _polygonal(shapely.intersection(region, shapely.box(*rect))))
    land = shapely.union_all([shapely.Polygon(v) for v in land_pieces]) if len(land_pieces) else None
    closed = shapely.difference(simplified, land) if land is not None else simplified
    return pieces, {**rep, "piece_count": len(pieces), "max_piece_vertices": check["max_piece_vertices"],
                    "closed_area": float(closed.area), "region_area": float(region.area),
                    "simplified_area": float(simplified.area), **sinfo}


def check_endpoints_free(pieces: list[np.ndarray], points: dict, what: str) -> None:
    """Raise :class:`IceError` when a named point ``{name: ((x, y), latlon)}`` lies in ``pieces``."""
    if not pieces:
        return
    u = shapely.union_all([shapely.Polygon(v) for v in pieces])
    for name, (p, ll) in points.items():
        if shapely.contains_xy(u, float(p[0]), float(p[1])):
            raise IceError(f"{name} {list(ll)} (lat, lon) lies in {what}; raise the limit, shrink the buffer "
                           f"or move the {name}")


def filter_roadmap(vertices: np.ndarray, edges: np.ndarray, ice_pieces: list[np.ndarray]):
    """The roadmap with every vertex inside and every edge through an ice piece removed.

    Vertices keep their order (start 0 and goal 1 stay first when kept). Returns
    ``(vertices, edges, connected)`` where ``connected`` says whether vertices 0 and
    1 survive and are still joined; ``(None, None, False)`` if either is removed.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    from ..core.geometry import Polygon, segments_collide

    v = np.asarray(vertices, float)
    e = np.asarray(edges, int)
    obs = [Polygon(np.asarray(p, float)) for p in ice_pieces]
    if not obs:
        return v, e, True
    keep = np.ones(len(v), bool)
    for ob in obs:
        keep &= ob.signed_distance(v) > 0
    if not (keep[0] and keep[1]):
        return None, None, False
    ok = keep[e[:, 0]] & keep[e[:, 1]]
    ok[ok] = ~segments_collide(obs, v[e[ok, 0]], v[e[ok, 1]])
    new = -np.ones(len(v), int)
    new[keep] = np.arange(int(keep.sum()))
    v2, e2 = v[keep], new[e[ok]]
    if len(e2) == 0:
        return v2, e2, False
    n = len(v2)
    g = coo_matrix((np.ones(len(e2)), (e2[:, 0], e2[:, 1])), shape=(n, n))
    _, lab = connected_components(g, directed=False)
    return v2, e2, bool(lab[0] == lab[1])
