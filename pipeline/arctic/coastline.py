"""Coastline to convex obstacles: land in planning units, simplified, decomposed.

Pipeline (all pure except :func:`load_natural_earth_land`):

1. :func:`load_natural_earth_land` reads Natural Earth land polygons (lon/lat
   degrees) through cartopy's offline ``pre_existing_data_dir``.
2. :func:`project_land` clips them to a lon/lat window, projects them with a
   caller-supplied ``project(lon, lat) -> (x, y)`` (planning units) and clips to
   the planning rectangle.
3. :func:`treat_small_islands` replaces islands below an area threshold by a
   buffered convex hull (``mode="hull"``, a single no-go piece that contains
   the island) or keeps them unchanged (``mode="keep"``). Islands are never
   dropped, so nothing that is land becomes navigable.
4. :func:`simplify_conservative` buffers, simplifies and fills holes so the
   simplified land *contains* the true land.
5. :func:`convex_decomposition` triangulates each polygon (constrained
   Delaunay) and merges triangles into maximal convex pieces (Hertel-Mehlhorn).
6. :func:`check_decomposition` verifies convexity, exact union and coverage.

Geometry is shapely 2; every coordinate here is in planning units
(projected metres / scale) unless a name says ``lonlat``.
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import Callable

import numpy as np
import shapely
from ..core.errors import PipelineError
from .params import ObstacleParams

__all__ = [
    "ObstacleError",
    "load_natural_earth_land",
    "project_land",
    "fill_holes",
    "treat_small_islands",
    "simplify_conservative",
    "triangulate",
    "hertel_mehlhorn",
    "convex_decomposition",
    "check_decomposition",
    "pieces_to_geojson",
]

Projector = Callable[[np.ndarray, np.ndarray], tuple]


class ObstacleError(PipelineError, ValueError):
    """Bad input or a failed invariant while building obstacles."""


# --------------------------------------------------------------------------- loading (I/O)

def load_natural_earth_land(cartopy_dir: str | Path, resolution: str) -> list:
    """Natural Earth land polygons (lon/lat degrees) from an offline cartopy data dir.

    ``cartopy_dir`` is the folder holding ``shapefiles/natural_earth/physical``;
    ``resolution`` is ``"10m"``, ``"50m"`` or ``"110m"``. Returns a list of
    shapely (Multi)Polygons. Raises :class:`ObstacleError` when the shapefile is
    absent (no download is attempted).
    """
    if resolution not in ("10m", "50m", "110m"):
        raise ObstacleError(f"land resolution must be '10m', '50m' or '110m', got {resolution!r}")
    cartopy_dir = Path(cartopy_dir)
    shp = cartopy_dir / "shapefiles" / "natural_earth" / "physical" / f"ne_{resolution}_land.shp"
    if not shp.is_file():
        raise ObstacleError(
            f"Natural Earth land shapefile not found: {shp} (set the data dir or "
            f"obstacles.cartopy_dir so that it points at a cartopy pre_existing_data_dir)"
        )
    import cartopy
    from cartopy.io import shapereader

    cartopy.config["pre_existing_data_dir"] = str(cartopy_dir)
    path = shapereader.natural_earth(resolution=resolution, category="physical", name="land")
    return list(shapereader.Reader(path).geometries())


# --------------------------------------------------------------------------- projection

def _polygonal(g) -> shapely.Geometry:
    """Keep only the polygonal part of ``g`` (drops points/lines from overlays)."""
    parts = [p for p in shapely.get_parts(g) if p.geom_type in ("Polygon", "MultiPolygon")]
    out = []
    for p in parts:
        out.extend(shapely.get_parts(p))
    out = [p for p in out if not p.is_empty and p.area > 0]
    return shapely.MultiPolygon(out) if out else shapely.MultiPolygon()


def project_land(
    land_lonlat: list,
    project: Projector,
    rect: tuple[float, float, float, float],
    lonlat_window: tuple[float, float, float, float],
) -> shapely.MultiPolygon:
    """Clip land to ``lonlat_window`` (W, S, E, N deg), project, clip to ``rect``.

    ``project(lon, lat)`` maps degree arrays (n,) to planning-unit arrays (n,);
    ``rect`` is (xmin, ymin, xmax, ymax) in planning units. Returns the land
    inside the rectangle as a valid MultiPolygon (planning units).
    """
    window = shapely.box(*lonlat_window)
    near = [g for g in land_lonlat if g.intersects(window)]
    if not near:
        return shapely.MultiPolygon()
    clipped = shapely.intersection(shapely.union_all(near), window)

    def _tf(xy: np.ndarray) -> np.ndarray:
        x, y = project(xy[:, 0], xy[:, 1])
        return np.column_stack([np.asarray(x, float), np.asarray(y, float)])

    projected = shapely.make_valid(shapely.transform(_polygonal(clipped), _tf))
    return _polygonal(shapely.intersection(_polygonal(projected), shapely.box(*rect)))


def fill_holes(geom) -> shapely.MultiPolygon:
    """Union of the exteriors of ``geom``'s polygons (enclosed water becomes land).

    Water fully enclosed by land cannot be reached from the sea, so treating
    it as land is conservative.
    """
    ext = [shapely.Polygon(p.exterior) for p in shapely.get_parts(_polygonal(geom))]
    return _polygonal(shapely.union_all(ext)) if ext else shapely.MultiPolygon()


def treat_small_islands(land, min_area: float, mode: str, hull_buffer: float = 0.0):
    """Handle islands with area below ``min_area`` (planning units squared).

    ``mode="hull"`` replaces each such island by its convex hull buffered by
    ``hull_buffer`` (a convex no-go region containing the island);
    ``mode="keep"`` leaves them as they are. Returns ``(land, n_small)``.
    """
    if mode not in ("hull", "keep"):
        raise ObstacleError(f"small_islands mode must be 'hull' or 'keep', got {mode!r}")
    parts = list(shapely.get_parts(_polygonal(land)))
    small = [p for p in parts if p.area < min_area]
    if mode == "keep" or not small:
        return _polygonal(land), len(small)
    big = [p for p in parts if p.area >= min_area]
    hulls = [p.convex_hull.buffer(hull_buffer, quad_segs=2) if hull_buffer > 0 else p.convex_hull for p in small]
    return _polygonal(shapely.union_all(big + hulls)), len(small)


def simplify_conservative(
    land,
    tol: float,
    rect: tuple[float, float, float, float],
    buffer_factors: tuple[float, ...],
    repair: bool = True,
) -> tuple[shapely.MultiPolygon, dict]:
    """Simplify ``land`` so that the result still contains it.

    For each factor ``f`` in ``buffer_factors``: buffer by ``f * tol``,
    Douglas-Peucker simplify with ``tol``, fill holes and clip to ``rect``;
    with ``repair`` the few slivers of land the simplifier cut off (GEOS's
    topology-preserving simplifier can move an edge slightly more than
    ``tol``) are covered by small convex caps. The first result that covers
    the original land (uncovered area <= 1e-12 of the land area) is returned
    with an info dict (``buffer_factor``, ``uncovered_area``,
    ``patched_slivers``). ``tol <= 0`` returns the
    hole-filled land unchanged.
    """
    box = shapely.box(*rect)
    land = _polygonal(shapely.intersection(_polygonal(land), box))
    if tol <= 0:
        return fill_holes(land), {"buffer_factor": 0.0, "uncovered_area": 0.0, "patched_slivers": 0}
    area = max(land.area, 1e-300)
    for f in buffer_factors:
        s = shapely.simplify(land.buffer(f * tol, quad_segs=4), tol, preserve_topology=True)
        s = fill_holes(shapely.intersection(fill_holes(s), box))
        s = shapely.make_valid(s)
        s = _polygonal(s)
        gaps = _polygonal(shapely.difference(land, s))
        n_patched = 0
        if repair and not gaps.is_empty:
            # patch the few slivers the simplifier cut off with small convex caps
            caps = [g.convex_hull.buffer(0.25 * tol, quad_segs=1) for g in shapely.get_parts(gaps)]
            n_patched = len(caps)
            s = _polygonal(shapely.intersection(shapely.union_all([s] + caps), box))
            s = fill_holes(s)
        uncovered = float(shapely.difference(land, s).area)
        if uncovered <= 1e-12 * area:
            return s, {"buffer_factor": float(f), "uncovered_area": uncovered, "patched_slivers": n_patched}
    raise ObstacleError(
        f"conservative simplification with tol={tol} did not cover the land "
        f"(uncovered area {uncovered:.3g}) for buffer factors {buffer_factors}"
    )


# --------------------------------------------------------------------------- decomposition

def triangulate(poly: shapely.Polygon) -> list[np.ndarray]:
    """Constrained Delaunay triangles of ``poly``: list of (3, 2) CCW arrays."""
    tris = shapely.get_parts(shapely.constrained_delaunay_triangles(poly))
    out = []
    for t in tris:
        c = np.asarray(t.exterior.coords)[:3]
        a2 = (c[1, 0] - c[0, 0]) * (c[2, 1] - c[0, 1]) - (c[1, 1] - c[0, 1]) * (c[2, 0] - c[0, 0])
        if a2 == 0:
            continue
        out.append(c if a2 > 0 else c[::-1].copy())
    return out


def _turn(p, q, r) -> tuple[float, float]:
    """Cross product of (q - p) x (r - q) and the product of the edge lengths."""
    e1 = (q[0] - p[0], q[1] - p[1])
    e2 = (r[0] - q[0], r[1] - q[1])
    cross = e1[0] * e2[1] - e1[1] * e2[0]
    return cross, float(np.hypot(*e1) * np.hypot(*e2))


def hertel_mehlhorn(triangles: list[np.ndarray], rel_tol: float = 1e-14) -> list[np.ndarray]:
    """Merge a triangulation into convex pieces by removing inessential diagonals.

    ``triangles`` are (3, 2) CCW arrays that share exact vertex coordinates.
    Diagonals are visited longest first; one is removed when both of its
    endpoints stay convex (turn cross product >= ``-rel_tol`` times the edge
    lengths' product) in the merged polygon. Returns CCW (k, 2) arrays.
    """
    index: dict[tuple[float, float], int] = {}
    coords: list[tuple[float, float]] = []

    def vid(p) -> int:
        key = (float(p[0]), float(p[1]))
        if key not in index:
            index[key] = len(coords)
            coords.append(key)
        return index[key]

    pieces: dict[int, list[int]] = {}
    owner: dict[tuple[int, int], int] = {}
    for k, t in enumerate(triangles):
        cyc = [vid(p) for p in t]
        pieces[k] = cyc
        for i in range(3):
            owner[(cyc[i], cyc[(i + 1) % 3])] = k
    diagonals = {(a, b) for (a, b) in owner if (b, a) in owner and a < b}
    pts = coords
    order = sorted(diagonals, key=lambda e: -np.hypot(pts[e[0]][0] - pts[e[1]][0], pts[e[0]][1] - pts[e[1]][1]))
    for a, b in order:
        p_id, q_id = owner.get((a, b)), owner.get((b, a))
        if p_id is None or q_id is None or p_id == q_id:
            continue
        P, Q = pieces[p_id], pieces[q_id]
        ia, iq = P.index(a), Q.index(b)
        # P: ..., a, b, ...  ; Q: ..., b, a, ...
        p_rot = P[ia + 1:] + P[:ia + 1]          # starts at b, ends at a
        q_rot = Q[iq + 1:] + Q[:iq + 1]          # starts at a, ends at b
        merged = p_rot + q_rot[1:-1]             # b ... a, (Q's interior), back to b
        n = len(merged)
        ok = True
        for v in (a, b):
            i = merged.index(v)
            cross, scale = _turn(pts[merged[i - 1]], pts[merged[i]], pts[merged[(i + 1) % n]])
            if cross < -rel_tol * scale:
                ok = False
                break
        if not ok:
            continue
        for i in range(len(Q)):
            owner[(Q[i], Q[(i + 1) % len(Q)])] = p_id
        del owner[(a, b)], owner[(b, a)]
        pieces[p_id] = merged
        del pieces[q_id]
    out = []
    for cyc in pieces.values():
        out.append(np.array([pts[i] for i in cyc], dtype=float))
    return out


def convex_decomposition(land) -> list[np.ndarray]:
    """Convex pieces (CCW (k, 2) arrays) whose union is ``land`` (planning units)."""
    pieces: list[np.ndarray] = []
    for poly in shapely.get_parts(_polygonal(land)):
        pieces.extend(hertel_mehlhorn(triangulate(poly)))
    return pieces


def _is_convex_ccw(v: np.ndarray, rel_tol: float = 1e-12) -> bool:
    """True when ``v`` (k, 2) is a counter-clockwise convex polygon."""
    e = np.roll(v, -1, axis=0) - v
    ln = np.linalg.norm(e, axis=1)
    if np.any(ln <= 0):
        return False
    cross = e[:, 0] * np.roll(e[:, 1], -1) - e[:, 1] * np.roll(e[:, 0], -1)
    area2 = float(np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1]))
    return area2 > 0 and bool(np.all(cross >= -rel_tol * ln * np.roll(ln, -1)))


def check_decomposition(pieces: list[np.ndarray], simplified, true_land) -> dict:
    """Verify the decomposition; returns metrics, raises :class:`ObstacleError` on failure.

    Checks: every piece convex and CCW; the pieces' union equals ``simplified``
    (relative symmetric-difference area <= 1e-9); ``true_land`` is covered
    (uncovered area <= 1e-9 of its area).
    """
    bad = [i for i, v in enumerate(pieces) if not _is_convex_ccw(v)]
    if bad:
        raise ObstacleError(f"{len(bad)} piece(s) are not convex CCW polygons, first index {bad[0]}")
    polys = [shapely.Polygon(v) for v in pieces]
    union = shapely.union_all(polys) if polys else shapely.MultiPolygon()
    s_area = max(float(simplified.area), 1e-300)
    sym = float(shapely.symmetric_difference(union, simplified).area)
    rel = sym / s_area
    sum_areas = float(sum(p.area for p in polys))
    if rel > 1e-9:
        raise ObstacleError(f"pieces' union differs from the simplified land: relative area {rel:.3g}")
    t_area = max(float(true_land.area), 1e-300)
    uncovered = float(shapely.difference(true_land, union).area) if not true_land.is_empty else 0.0
    if uncovered > 1e-9 * t_area:
        raise ObstacleError(f"pieces do not cover the true land: uncovered area {uncovered:.3g}")
    return {
        "piece_count": len(pieces),
        "all_convex": True,
        "union_rel_area_difference": rel,
        "overlap_rel_area": abs(sum_areas - float(union.area)) / s_area,
        "true_land_uncovered_area": uncovered,
        "simplified_land_area": float(simplified.area),
        "true_land_area": float(true_land.area),
        "max_piece_vertices": int(max((len(v) for v in pieces), default=0)),
    }


def pieces_to_geojson(pieces: list[np.ndarray], unproject: Projector, densify: float = 0.05) -> dict:
    """GeoJSON FeatureCollection (lon/lat) of the convex pieces.

    ``unproject(x, y)`` maps planning units to (lon, lat) degrees; edges are
    densified to ``densify`` planning units first so the straight planning
    edges keep their shape on a map.
    """
    features = []
    for i, v in enumerate(pieces):
        ring = shapely.segmentize(shapely.LinearRing(v), densify) if densify > 0 else shapely.LinearRing(v)
        xy = np.asarray(ring.coords)
        lon, lat = unproject(xy[:, 0], xy[:, 1])
        coords = [[float(a), float(b)] for a, b in zip(lon, lat)]
        features.append({
            "type": "Feature",
            "properties": {"piece": i, "n_vertices": int(len(v))},
            "geometry": {"type": "Polygon", "coordinates": [coords]},
        })
    return {"type": "FeatureCollection", "features": features}


# --------------------------------------------------------------------------- Arctic land pieces

def build_obstacles(frame, land_lonlat: list, op: ObstacleParams) -> tuple[list[np.ndarray], dict, dict]:
    """Convex land pieces for ``frame`` from Natural Earth polygons (lon/lat).

    Returns ``(pieces, report, geojson)``: CCW (k, 2) arrays in planning
    units, a metrics dict (piece count, checks, timings) and a GeoJSON
    FeatureCollection of the pieces in lon/lat.
    """
    t0 = time.perf_counter()
    true_land = project_land(land_lonlat, frame.to_plan, frame.rect, frame.lonlat_window())
    land, n_small = treat_small_islands(
        true_land, op.small_island_area, op.small_islands, 0.0
    )
    simplified, sinfo = simplify_conservative(
        land, op.simplify_tol, frame.rect, tuple(float(f) for f in op.buffer_factors)
    )
    pieces = convex_decomposition(simplified)
    check = check_decomposition(pieces, simplified, true_land)
    geojson = pieces_to_geojson(pieces, frame.to_lonlat)
    report = {
        **check,
        "paper_piece_count": 90,
        "resolution": op.resolution,
        "simplify_tol": op.simplify_tol,
        **sinfo,
        "small_islands": op.small_islands,
        "small_island_area": op.small_island_area,
        "n_small_islands": int(n_small),
        "n_land_polygons": int(len(shapely.get_parts(true_land))),
        "n_simplified_polygons": int(len(shapely.get_parts(simplified))),
        "domain_area": float((frame.rect[2] - frame.rect[0]) * (frame.rect[3] - frame.rect[1])),
        "seconds": round(time.perf_counter() - t0, 3),
    }
    return pieces, report, geojson
