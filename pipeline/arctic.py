"""Arctic case-study stages: ingest -> frame -> obstacles -> roadmap -> truth -> GP -> importance -> scenario.

Every stage is a thin ``run_<stage>(params)`` that reads and writes files
(``params`` is the whole parsed params.yaml; this module reads its
``arctic`` key, merged over :data:`DEFAULT_PARAMS`), around a pure
``build_<stage>`` core that takes and returns in-memory objects.

Planning units: metres in the planning CRS (``frame.crs``, EPSG:3413 by
default) divided by ``frame.scale`` (1e5, so one unit is 100 km). The CRS
and scale are stored in ``frame.json`` and in the scenario, so everything maps
back to lat/lon with :class:`PlanningFrame`.

Files (``out_dir`` = ``data/processed/arctic`` by default):

=====================  ============================================================
``seaice.nc``          normalised sea-ice field on the source grid (ingest)
``frame.json``         CRS, scale, domain rectangle, planning grid, region
``obstacles.json``     convex pieces (planning units) + decomposition report
``obstacles.geojson``  the same pieces in lon/lat
``roadmap.json``       roadmap vertices / edges (start = 0, goal = 1)
``truth.nc``           truth sea-ice field on the planning grid (NaN on land)
``importance.nc``      importance field I and its density over free space
``test_points.json``   m test points drawn from the density
``scenario.yaml``      the Arctic scenario (pipeline.scenario schema)
``metrics/obstacles.json``, ``metrics/roadmap.json``, ``metrics/gp.json``
=====================  ============================================================
"""
from __future__ import annotations

import copy
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import shapely

from .config import project_path as _path
from .errors import PipelineError
from . import ingest as _ingest
from . import obstacles as _obs
from . import roadmap as _rm
from .io import atomic_path, read_json, write_json

__all__ = [
    "ArcticError",
    "DEFAULT_PARAMS",
    "arctic_params",
    "PlanningFrame",
    "build_frame",
    "build_obstacles",
    "build_roadmap",
    "build_truth",
    "build_gp_fit",
    "build_importance",
    "draw_test_points",
    "build_scenario",
    "run_era5",
    "run_ingest",
    "run_frame",
    "run_obstacles",
    "run_roadmap",
    "run_truth",
    "run_gp",
    "run_importance",
    "run_scenario",
    "run_all",
]


class ArcticError(PipelineError, ValueError):
    """Bad Arctic-stage input (params, land start/goal, empty region); message names the cause."""


#: Defaults for the ``arctic:`` block of params.yaml (same nesting).
DEFAULT_PARAMS: dict = {
    "data_dir": None,            # null -> $PIPELINE_DATA_DIR -> <project>/../shared/data
    "out_dir": "data/processed/arctic",
    "metrics_dir": "metrics",
    "seed": 0,
    "ingest": {
        "source": "preset",      # preset | file | era5
        "preset": "nsidc0081_2024-08-20",   # or g02202_2021-12-31, cmip6_2020-04
        "input": None,           # source=file: path or glob (relative to data_dir or cwd)
        "variable": None,        # null: preset's / auto-detected
        "date": None,            # YYYY-MM-DD, YYYY-MM or [START, END] (mean); null: preset's
        "layout": None,          # null: auto (era5 | nsidc | cmip6)
    },
    "era5": {
        "dataset": "reanalysis-era5-single-levels",  # or derived-era5-single-levels-daily-statistics
        "dates": ["2024-08-20", "2024-08-20"],
        "times": ["12:00"],
        "download_dir": "data/raw/era5",
    },
    "frame": {
        "lat_min": 67.0, "lat_max": 80.0, "lon_min": -130.0, "lon_max": -60.0,
        "crs": "EPSG:3413",      # or EPSG:3411
        "scale": 1.0e5,          # projected metres per planning unit
        "grid_spacing": 0.25,    # planning grid cell size (planning units)
    },
    "obstacles": {
        "cartopy_dir": None,     # null -> <data_dir>/cartopy
        "resolution": "50m",
        "simplify_tol": 0.075,   # planning units (7.5 km)
        "buffer_factors": [1.0, 1.25, 1.5, 2.0, 3.0],
        "small_islands": "hull", # hull (convex no-go cap) | keep
        "small_island_area": 0.05,   # planning units^2 (1 unit^2 = 10^4 km^2)
    },
    "roadmap": {
        "start": [74.3, -80.0],  # lat, lon (Lancaster Sound)
        "goal": [70.8, -124.0],  # lat, lon (Amundsen Gulf)
        "scheme": "geodesic",    # geodesic (farthest-point in water distance) | lattice
        "n_vertices": 30,        # scheme geodesic: target vertex count after pruning (start, goal included)
        "spacing": 2.0,          # scheme lattice (planning units)
        "clearance": 0.1,        # vertices' distance from land (planning units)
        "candidate_spacing": 0.1,
        "corridor_factor": 1.6,  # keep points with d(s,p)+d(p,g) <= factor * d(s,g)
        "max_edge_length": 5.0,  # planning units
        "detour_factor": 1.3,    # bridge Voronoi neighbours whose graph path is longer than this x water path
        "max_extra_vertices": 15,  # cap on optional (non-connecting) bridge vertices
        "prune_off_path": True,
    },
    "gp": {
        "n_points": 1000,        # seeded subsample of ocean cells
        "n_restarts": 2,
    },
    "importance": {
        "raster": None,          # netCDF with lat/lon coords; null -> bumps below
        "variable": None,
        "floor": 0.05,           # added everywhere in free space (relative to bump weights)
        "points": [              # [name, lat, lon, radius_km, weight]
            ["Lancaster Sound", 74.2, -84.0, 150.0, 1.0],
            ["Barrow Strait", 74.4, -95.0, 150.0, 1.0],
            ["Viscount Melville Sound", 74.0, -106.0, 200.0, 0.8],
            ["M'Clintock Channel", 71.8, -102.0, 150.0, 0.6],
            ["Amundsen Gulf", 70.6, -122.0, 150.0, 0.8],
        ],
        "n_test_points": 30,
    },
    "scenario": {
        "name": "arctic_caa",
        "budget_factor": 1.5,    # x shortest roadmap path start -> goal
        "n_measurements": 60,
    },
}


def _merge(base: dict, over: dict | None) -> dict:
    out = copy.deepcopy(base)
    for k, v in (over or {}).items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def arctic_params(params: dict | None) -> dict:
    """The ``arctic`` block of ``params`` merged over :data:`DEFAULT_PARAMS`.

    Accepts the whole params.yaml dict (with an ``arctic`` key) or ``None``.
    Unknown keys raise :class:`ArcticError` so typos do not pass silently.
    ``arctic.data_dir`` falls back to the top-level ``data_dir``.
    """
    if params is None:
        params = {}
    if not isinstance(params, dict):
        raise ArcticError(f"params must be a mapping, got {type(params).__name__}")
    block = params.get("arctic", {}) or {}
    if not isinstance(block, dict):
        raise ArcticError("params 'arctic' must be a mapping")

    def check(d, ref, path):
        for k, v in d.items():
            if k not in ref:
                raise ArcticError(f"unknown parameter arctic.{path}{k}")
            if isinstance(ref[k], dict) and isinstance(v, dict):
                check(v, ref[k], f"{path}{k}.")

    check(block, DEFAULT_PARAMS, "")
    merged = _merge(DEFAULT_PARAMS, block)
    if not merged["data_dir"] and params.get("data_dir"):
        merged["data_dir"] = params["data_dir"]       # the project-wide data_dir
    return merged




def _out(ap: dict, name: str) -> Path:
    return _path(ap["out_dir"]) / name


def _metrics(ap: dict, name: str) -> Path:
    return _path(ap["metrics_dir"]) / name


# --------------------------------------------------------------------------- frame

@dataclass(frozen=True)
class PlanningFrame:
    """Planning coordinates: ``crs`` (pyproj input string), ``scale`` m/unit, domain rectangle.

    ``rect`` is (xmin, ymin, xmax, ymax) in planning units, snapped outward to
    multiples of ``grid_spacing``; ``bbox`` is the lat/lon region
    (lat_min, lat_max, lon_min, lon_max) the rectangle covers.
    """

    crs: str
    scale: float
    rect: tuple
    grid_spacing: float
    bbox: tuple

    def _tf(self, inverse: bool):
        import pyproj

        if inverse:
            return pyproj.Transformer.from_crs(self.crs, "EPSG:4326", always_xy=True)
        return pyproj.Transformer.from_crs("EPSG:4326", self.crs, always_xy=True)

    def to_plan(self, lon, lat) -> tuple[np.ndarray, np.ndarray]:
        """Degrees (n,) -> planning units (n,)."""
        x, y = self._tf(False).transform(np.asarray(lon, float), np.asarray(lat, float))
        return np.asarray(x) / self.scale, np.asarray(y) / self.scale

    def to_lonlat(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """Planning units (n,) -> (lon, lat) degrees (n,)."""
        lon, lat = self._tf(True).transform(np.asarray(x, float) * self.scale, np.asarray(y, float) * self.scale)
        return np.asarray(lon), np.asarray(lat)

    def proj4(self) -> str:
        """The planning CRS as a proj string (what the scenario stores)."""
        import pyproj

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            return pyproj.CRS.from_user_input(self.crs).to_proj4()

    def grid(self) -> tuple[np.ndarray, np.ndarray]:
        """Cell-centre coordinates ``(xs (nx,), ys (ny,))`` of the planning grid."""
        h = self.grid_spacing
        x0, y0, x1, y1 = self.rect
        nx, ny = int(round((x1 - x0) / h)), int(round((y1 - y0) / h))
        return x0 + h * (np.arange(nx) + 0.5), y0 + h * (np.arange(ny) + 0.5)

    def region_polygon(self, n: int = 200) -> shapely.Polygon:
        """The lat/lon region boundary, densified with ``n`` points a side, in planning units."""
        s, nn, w, e = self.bbox
        lon = np.concatenate([np.linspace(w, e, n), np.full(n, e), np.linspace(e, w, n), np.full(n, w)])
        lat = np.concatenate([np.full(n, s), np.linspace(s, nn, n), np.full(n, nn), np.linspace(nn, s, n)])
        x, y = self.to_plan(lon, lat)
        return shapely.make_valid(shapely.Polygon(np.column_stack([x, y])))

    def lonlat_window(self, margin: float = 1.0) -> tuple[float, float, float, float]:
        """(W, S, E, N) degrees covering the rectangle, with ``margin`` degrees."""
        x0, y0, x1, y1 = self.rect
        gx, gy = np.meshgrid(np.linspace(x0, x1, 60), np.linspace(y0, y1, 60))
        lon, lat = self.to_lonlat(gx.ravel(), gy.ravel())
        if np.ptp(lon) > 300:
            raise ArcticError("the planning rectangle straddles the antimeridian or the pole; not supported")
        return (float(lon.min() - margin), float(max(lat.min() - margin, -89.9)),
                float(lon.max() + margin), float(min(lat.max() + margin, 89.9)))

    def as_dict(self) -> dict:
        return {"crs": self.crs, "proj4": self.proj4(), "scale": float(self.scale),
                "rect": [float(v) for v in self.rect], "grid_spacing": float(self.grid_spacing),
                "bbox": {"lat_min": self.bbox[0], "lat_max": self.bbox[1],
                         "lon_min": self.bbox[2], "lon_max": self.bbox[3]}}

    @classmethod
    def from_dict(cls, d: dict) -> "PlanningFrame":
        b = d["bbox"]
        return cls(d["crs"], float(d["scale"]), tuple(d["rect"]), float(d["grid_spacing"]),
                   (b["lat_min"], b["lat_max"], b["lon_min"], b["lon_max"]))


def build_frame(frame_params: dict) -> PlanningFrame:
    """Planning frame from ``arctic.frame`` params (validated).

    The rectangle is the bounding box, in the planning CRS, of the densified
    lat/lon region boundary, snapped outward to the grid spacing.
    """
    import pyproj

    fp = frame_params
    try:
        s, n, w, e = (float(fp[k]) for k in ("lat_min", "lat_max", "lon_min", "lon_max"))
        scale, h = float(fp["scale"]), float(fp["grid_spacing"])
    except (KeyError, TypeError, ValueError) as exc:
        raise ArcticError(f"arctic.frame needs numeric lat_min, lat_max, lon_min, lon_max, scale, grid_spacing: {exc}") from None
    if not (-90 < s < n <= 90 and -180 <= w < e <= 180):
        raise ArcticError(f"arctic.frame region must satisfy lat_min < lat_max, lon_min < lon_max (got {s}, {n}, {w}, {e})")
    if scale <= 0 or h <= 0:
        raise ArcticError("arctic.frame scale and grid_spacing must be > 0")
    try:
        crs = pyproj.CRS.from_user_input(fp["crs"])
    except pyproj.exceptions.CRSError as exc:
        raise ArcticError(f"arctic.frame.crs {fp['crs']!r} is not a CRS: {exc}") from None
    if not crs.is_projected:
        raise ArcticError(f"arctic.frame.crs {fp['crs']!r} must be a projected (metric) CRS")
    tmp = PlanningFrame(str(fp["crs"]), scale, (0, 0, 1, 1), h, (s, n, w, e))
    poly = tmp.region_polygon()
    x0, y0, x1, y1 = poly.bounds
    rect = (np.floor(x0 / h) * h, np.floor(y0 / h) * h, np.ceil(x1 / h) * h, np.ceil(y1 / h) * h)
    return PlanningFrame(str(fp["crs"]), scale, tuple(float(v) for v in rect), h, (s, n, w, e))


# --------------------------------------------------------------------------- obstacles

def build_obstacles(frame: PlanningFrame, land_lonlat: list, op: dict) -> tuple[list[np.ndarray], dict, dict]:
    """Convex land pieces for ``frame`` from Natural Earth polygons (lon/lat).

    Returns ``(pieces, report, geojson)``: CCW (k, 2) arrays in planning
    units, a metrics dict (piece count, checks, timings) and a GeoJSON
    FeatureCollection of the pieces in lon/lat.
    """
    t0 = time.perf_counter()
    true_land = _obs.project_land(land_lonlat, frame.to_plan, frame.rect, frame.lonlat_window())
    land, n_small = _obs.treat_small_islands(
        true_land, float(op["small_island_area"]), op["small_islands"], 0.0
    )
    simplified, sinfo = _obs.simplify_conservative(
        land, float(op["simplify_tol"]), frame.rect, tuple(float(f) for f in op["buffer_factors"])
    )
    pieces = _obs.convex_decomposition(simplified)
    check = _obs.check_decomposition(pieces, simplified, true_land)
    geojson = _obs.pieces_to_geojson(pieces, frame.to_lonlat)
    report = {
        **check,
        "paper_piece_count": 90,
        "resolution": op["resolution"],
        "simplify_tol": float(op["simplify_tol"]),
        **sinfo,
        "small_islands": op["small_islands"],
        "small_island_area": float(op["small_island_area"]),
        "n_small_islands": int(n_small),
        "n_land_polygons": int(len(shapely.get_parts(true_land))),
        "n_simplified_polygons": int(len(shapely.get_parts(simplified))),
        "domain_area": float((frame.rect[2] - frame.rect[0]) * (frame.rect[3] - frame.rect[1])),
        "seconds": round(time.perf_counter() - t0, 3),
    }
    return pieces, report, geojson


def _land_union(pieces: list[np.ndarray]):
    return shapely.union_all([shapely.Polygon(v) for v in pieces]) if pieces else shapely.MultiPolygon()


def _polygons(pieces: list[np.ndarray]):
    from .scenario import Polygon

    return [Polygon(np.asarray(v, float)) for v in pieces]


def _latlon_point(frame: PlanningFrame, latlon, name: str) -> np.ndarray:
    try:
        lat, lon = (float(v) for v in latlon)
    except (TypeError, ValueError):
        raise ArcticError(f"{name} must be [lat, lon] in degrees, got {latlon!r}") from None
    if not (-90 <= lat <= 90 and -180 <= lon <= 180):
        raise ArcticError(f"{name} [lat, lon] = {latlon!r} is out of range")
    x, y = frame.to_plan([lon], [lat])
    return np.array([float(x[0]), float(y[0])])


def reachable_water(frame: PlanningFrame, land, start: np.ndarray, goal: np.ndarray | None = None,
                    names: tuple = ("start", "goal"), latlons: tuple = (None, None)):
    """The water component (rectangle minus ``land``) holding ``start`` (and ``goal``).

    Raises :class:`ArcticError` when the start or goal lies outside the
    rectangle, on land, or in water not connected to the other.
    """
    rect = shapely.box(*frame.rect)
    water = shapely.difference(rect, land)
    comps = list(shapely.get_parts(water))
    found = []
    for name, p, ll in zip(names, (start, goal), latlons):
        if p is None:
            continue
        where = f"{name} {ll} (lat, lon)" if ll is not None else f"{name} {np.round(p, 4).tolist()}"
        if not shapely.contains_xy(rect, p[0], p[1]):
            raise ArcticError(f"{where} lies outside the planning domain")
        hit = [i for i, c in enumerate(comps) if shapely.contains_xy(c, p[0], p[1])]
        if not hit:
            raise ArcticError(f"{where} lies on land (inside the simplified Natural Earth land); choose open water")
        found.append(hit[0])
    if len(set(found)) > 1:
        raise ArcticError("start and goal lie in water bodies that are not connected")
    return comps[found[0]]


# --------------------------------------------------------------------------- roadmap

def build_roadmap(frame: PlanningFrame, pieces: list[np.ndarray], rp: dict, seed: int = 0,
                  true_land=None) -> tuple[_rm.Roadmap, dict]:
    """Roadmap over the water reachable from the start; returns ``(roadmap, metrics)``.

    Vertices are restricted to the lat/lon region; ``true_land`` (optional,
    planning units) gives a sharper "on land" error for start/goal.
    """
    t0 = time.perf_counter()
    start = _latlon_point(frame, rp["start"], "roadmap.start")
    goal = _latlon_point(frame, rp["goal"], "roadmap.goal")
    if true_land is not None:
        for name, p, ll in (("start", start, rp["start"]), ("goal", goal, rp["goal"])):
            if shapely.contains_xy(true_land, p[0], p[1]):
                raise ArcticError(f"{name} {list(ll)} (lat, lon) lies on land (Natural Earth); choose open water")
    land = _land_union(pieces)
    water = reachable_water(frame, land, start, goal, latlons=(list(rp["start"]), list(rp["goal"])))
    target = int(rp["n_vertices"])
    rm = None
    try:
        # vertices off every simple start-goal path are pruned, so sample more until the target is met
        for n_sample in range(target, 4 * target + 1, max(2, target // 3)):
            cand = _rm.build_roadmap(
                water, _polygons(pieces), start, goal, scheme=rp["scheme"], n_vertices=n_sample,
                spacing=float(rp["spacing"]), clearance=float(rp["clearance"]),
                candidate_spacing=float(rp["candidate_spacing"]), corridor_factor=float(rp["corridor_factor"]),
                max_edge_length=float(rp["max_edge_length"]), detour_factor=float(rp["detour_factor"]),
                max_vertices=n_sample + int(rp["max_extra_vertices"]), prune=bool(rp["prune_off_path"]),
                region=frame.region_polygon(), seed=seed,
            )
            if rm is None or abs(cand.info["n_vertices"] - target) < abs(rm.info["n_vertices"] - target):
                rm = cand
                rm.info["n_sample"] = n_sample
            if cand.info["n_vertices"] >= target or rp["scheme"] != "geodesic":
                break
    except _rm.RoadmapError as exc:
        raise ArcticError(str(exc)) from None
    metrics = {**rm.info, "edge_length_max": float(rm.lengths.max()), "edge_length_mean": float(rm.lengths.mean()),
               "start": start.tolist(), "goal": goal.tolist(), "seconds": round(time.perf_counter() - t0, 3)}
    return rm, metrics


# --------------------------------------------------------------------------- fields

def _source_points(field, frame: PlanningFrame):
    """Valid source cells as planning-unit points (n, 2) and values (n,)."""
    sic = np.asarray(field["sic"].values, float)
    lat = np.asarray(field["lat"].values, float)
    lon = np.asarray(field["lon"].values, float)
    ok = np.isfinite(sic) & np.isfinite(lat) & np.isfinite(lon)
    x, y = frame.to_plan(lon[ok], lat[ok])
    return np.column_stack([x, y]), sic[ok]


def build_truth(field, frame: PlanningFrame, pieces: list[np.ndarray], reachable=None) -> dict:
    """Regrid the normalised field onto the planning grid (pure).

    Linear interpolation (Delaunay) of the valid source cells, then
    nearest-valid fill for water cells the interpolation leaves empty (coast
    and land cells of the source grid). Land (inside the pieces) is NaN.
    Returns a dict of arrays: ``xs`` (nx,), ``ys`` (ny,), ``sic`` (ny, nx),
    ``water`` / ``reachable`` (ny, nx) bool and ``info``.
    """
    from scipy.interpolate import LinearNDInterpolator
    from scipy.spatial import cKDTree

    pts, vals = _source_points(field, frame)
    x0, y0, x1, y1 = frame.rect
    pad = 2.0
    near = (pts[:, 0] > x0 - pad) & (pts[:, 0] < x1 + pad) & (pts[:, 1] > y0 - pad) & (pts[:, 1] < y1 + pad)
    pts, vals = pts[near], vals[near]
    land = _land_union(pieces)
    inside = shapely.contains_xy(shapely.box(*frame.rect), pts[:, 0], pts[:, 1])
    if not np.any(inside & ~shapely.contains_xy(land, pts[:, 0], pts[:, 1])):
        raise ArcticError("no valid (unmasked) sea-ice cell lies in the water of the planning domain")
    xs, ys = frame.grid()
    gx, gy = np.meshgrid(xs, ys)
    water = ~shapely.contains_xy(land, gx, gy)
    reach = shapely.contains_xy(reachable, gx, gy) if reachable is not None else water.copy()
    sic = np.full(gx.shape, np.nan)
    if len(pts) >= 3:
        sic[water] = LinearNDInterpolator(pts, vals)(gx[water], gy[water])
    empty = water & ~np.isfinite(sic)
    if empty.any():
        _, j = cKDTree(pts).query(np.column_stack([gx[empty], gy[empty]]))
        sic[empty] = vals[j]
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
    from .gp import fit_hyperparameters

    pts, vals = _source_points(field, frame)
    region = shapely.intersection(frame.region_polygon(), shapely.box(*frame.rect))
    ok = shapely.contains_xy(region, pts[:, 0], pts[:, 1]) & ~shapely.contains_xy(_land_union(pieces), pts[:, 0], pts[:, 1])
    pts, vals = pts[ok], vals[ok]
    if len(pts) < 10:
        raise ArcticError(f"only {len(pts)} valid ocean cells in the region; cannot fit the GP (all masked?)")
    if n_points < 10:
        raise ArcticError(f"arctic.gp.n_points must be >= 10, got {n_points}")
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


def build_importance(frame: PlanningFrame, free: np.ndarray, ip: dict, raster=None) -> dict:
    """Importance field I on the planning grid and its density over ``free`` (ny, nx) cells.

    ``raster`` (optional xarray Dataset with lat/lon coordinates) is
    interpolated linearly (0 outside); else Gaussian bumps from
    ``ip["points"]`` plus ``ip["floor"]``. The density integrates to 1 over
    free space (units: 1 / planning unit^2). Returns ``importance``,
    ``density`` (NaN outside free space), ``xs``, ``ys``.
    """
    xs, ys = frame.grid()
    gx, gy = np.meshgrid(xs, ys)
    if raster is not None:
        from scipy.interpolate import LinearNDInterpolator

        var = ip.get("variable") or next(iter(raster.data_vars))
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
        px, py = frame.to_plan(lon[ok], lat[ok])
        imp = LinearNDInterpolator(np.column_stack([px, py]), val[ok], fill_value=0.0)(gx, gy)
        source = "raster"
    else:
        imp = _gaussian_bumps(frame, gx, gy, ip["points"], float(ip["floor"]))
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


# --------------------------------------------------------------------------- scenario

def build_scenario(frame: PlanningFrame, pieces, roadmap: dict, gp: dict, test_points: np.ndarray,
                   sp: dict, meta: dict):
    """Assemble and validate the Arctic :class:`~pipeline.scenario.Scenario`.

    ``roadmap`` is the roadmap.json mapping (vertices, edges; start 0, goal
    1); the budget is ``budget_factor`` x the shortest roadmap path.
    """
    from .scenario import scenario_from_dict

    v = np.asarray(roadmap["vertices"], float)
    e = np.asarray(roadmap["edges"], int)
    length, _ = _rm.shortest_path(v, e, 0, 1)
    factor = float(sp["budget_factor"])
    if factor < 1.0:
        raise ArcticError(f"arctic.scenario.budget_factor must be >= 1, got {factor}")
    x0, y0, x1, y1 = frame.rect
    d = {
        "name": str(sp["name"]),
        "domain": {"xmin": x0, "xmax": x1, "ymin": y0, "ymax": y1},
        "obstacles": [{"type": "polygon", "vertices": np.asarray(p, float).tolist()} for p in pieces],
        "graph": {"vertices": v.tolist(), "edges": e.tolist()},
        "kernel": {"lengthscale": float(gp["lengthscale"]), "variance": float(gp["variance"]),
                   "noise_variance": float(gp["noise_variance"])},
        "test_points": np.asarray(test_points, float).tolist(),
        "start": v[0].tolist(),
        "goal": v[1].tolist(),
        "budget": float(factor * length),
        "n_measurements": int(sp["n_measurements"]),
        "crs": frame.proj4(),
        "scale": float(frame.scale),
        "meta": {**meta, "shortest_path_length": length, "budget_factor": factor,
                 "start_index": 0, "goal_index": 1, "piece_count": len(pieces)},
    }
    from .scenario import ScenarioError

    try:
        return scenario_from_dict(d)
    except ScenarioError as exc:
        raise ArcticError(f"the assembled Arctic scenario is invalid: {exc}") from None


# --------------------------------------------------------------------------- stage I/O

def _load_frame(ap: dict) -> PlanningFrame:
    p = _out(ap, "frame.json")
    if not p.is_file():
        raise ArcticError(f"{p} not found; run the arctic frame stage first")
    return PlanningFrame.from_dict(read_json(p))


def _load_pieces(ap: dict) -> list[np.ndarray]:
    p = _out(ap, "obstacles.json")
    if not p.is_file():
        raise ArcticError(f"{p} not found; run the arctic obstacles stage first")
    return [np.asarray(v, float) for v in read_json(p)["pieces"]]


def _data_dir(ap: dict) -> Path:
    return _ingest.resolve_data_dir(ap["data_dir"])


def _ingest_spec(ap: dict) -> dict:
    ip = ap["ingest"]
    src = ip["source"]
    if src == "preset":
        if ip["preset"] not in _ingest.PRESETS:
            raise ArcticError(f"unknown arctic.ingest.preset {ip['preset']!r}; choose from {sorted(_ingest.PRESETS)}")
        spec = dict(_ingest.PRESETS[ip["preset"]])
        for k in ("input", "variable", "date"):
            if ip[k] is not None:
                spec[k] = ip[k]
    elif src == "file":
        if not ip["input"]:
            raise ArcticError("arctic.ingest.source is 'file' but arctic.ingest.input is empty")
        spec = {"input": ip["input"], "variable": ip["variable"], "date": ip["date"]}
    elif src == "era5":
        ep = ap["era5"]
        spec = {"input": str(_path(ep["download_dir"]) / "era5_siconc_*.nc"),
                "variable": ip["variable"] or "siconc", "date": ip["date"] or list(ep["dates"])}
    else:
        raise ArcticError(f"arctic.ingest.source must be 'preset', 'file' or 'era5', got {src!r}")
    spec["layout"] = ip["layout"]
    return spec


def run_era5(params: dict) -> None:
    """Stage era5: the CDS requests for the frame's region, downloaded when selected.

    Always writes ``<download_dir>/requests.json`` (the requests that ERA5 input
    needs, and whether they were retrieved), so the stage has an output whatever
    the source; downloads with cdsapi only when ``ingest.source`` is ``era5``
    (a clear error without credentials).
    """
    from . import era5

    ap = arctic_params(params)
    f = ap["frame"]
    ep = ap["era5"]
    reqs = era5.build_requests(ep["dates"], era5.era5_area(f["lat_min"], f["lat_max"], f["lon_min"], f["lon_max"]),
                               dataset=ep["dataset"], times=ep["times"])
    selected = ap["ingest"]["source"] == "era5"
    paths = era5.download(reqs, _path(ep["download_dir"])) if selected else []
    write_json(_path(ep["download_dir"]) / "requests.json", {
        "selected": selected, "requests": [{"dataset": d, "request": r, "file": n} for d, r, n in reqs],
        "downloaded": [p.name for p in paths]})
    if selected:
        print(f"era5: {len(paths)} file(s) in {_path(ep['download_dir'])}")
    else:
        print(f"era5: arctic.ingest.source is not 'era5'; wrote {len(reqs)} request(s), downloaded nothing")


def run_ingest(params: dict) -> None:
    """Stage ingest: normalised sea-ice field -> ``<out_dir>/seaice.nc``."""
    ap = arctic_params(params)
    spec = _ingest_spec(ap)
    out = _out(ap, "seaice.nc")
    ds = _ingest.ingest_file(spec["input"], spec["variable"], spec["date"], out,
                             layout=spec["layout"], data_dir=_data_dir(ap))
    print(f"ingest: {ds.attrs['source']} {ds.attrs['variable']} {ds.attrs['date']} -> {out}")


def run_frame(params: dict) -> None:
    """Stage frame: planning CRS, scale and domain rectangle -> ``frame.json``."""
    ap = arctic_params(params)
    frame = build_frame(ap["frame"])
    write_json(_out(ap, "frame.json"), frame.as_dict())
    print(f"frame: {frame.crs} scale {frame.scale:g}, rect {np.round(frame.rect, 3).tolist()}")


def _cartopy_dir(ap: dict) -> Path:
    c = ap["obstacles"]["cartopy_dir"]
    return _path(c) if c else _data_dir(ap) / "cartopy"


def run_obstacles(params: dict) -> None:
    """Stage obstacles: convex land pieces -> ``obstacles.json``, ``obstacles.geojson``, metrics."""
    ap = arctic_params(params)
    frame = _load_frame(ap)
    op = ap["obstacles"]
    try:
        land = _obs.load_natural_earth_land(_cartopy_dir(ap), op["resolution"])
        pieces, report, geojson = build_obstacles(frame, land, op)
    except _obs.ObstacleError as exc:
        raise ArcticError(str(exc)) from None
    write_json(_out(ap, "obstacles.json"), {"pieces": [p.tolist() for p in pieces], "report": report})
    write_json(_out(ap, "obstacles.geojson"), geojson)
    write_json(_metrics(ap, "obstacles.json"), report)
    print(f"obstacles: {report['piece_count']} convex pieces (paper: 90) in {report['seconds']} s")


def run_roadmap(params: dict) -> None:
    """Stage roadmap: graph over the water -> ``roadmap.json``, ``metrics/roadmap.json``."""
    ap = arctic_params(params)
    frame = _load_frame(ap)
    pieces = _load_pieces(ap)
    true_land = None
    try:
        land = _obs.load_natural_earth_land(_cartopy_dir(ap), ap["obstacles"]["resolution"])
        true_land = _obs.project_land(land, frame.to_plan, frame.rect, frame.lonlat_window())
    except _obs.ObstacleError:
        pass
    rm, metrics = build_roadmap(frame, pieces, ap["roadmap"], int(ap["seed"]), true_land)
    write_json(_out(ap, "roadmap.json"), {"vertices": rm.vertices.tolist(), "edges": rm.edges.tolist(),
                                          "start_index": 0, "goal_index": 1, "info": rm.info})
    write_json(_metrics(ap, "roadmap.json"), metrics)
    print(f"roadmap: {metrics['n_vertices']} vertices, {metrics['n_edges']} edges, "
          f"shortest start-goal path {metrics['shortest_path_length']:.3f} units")


def _reachable(ap: dict, frame: PlanningFrame, pieces) -> Any:
    rmp = _out(ap, "roadmap.json")
    if not rmp.is_file():
        raise ArcticError(f"{rmp} not found; run the arctic roadmap stage first")
    v = np.asarray(read_json(rmp)["vertices"], float)
    return reachable_water(frame, _land_union(pieces), v[0], v[1])


def _grid_dataset(frame: PlanningFrame, xs, ys, data: dict, attrs: dict):
    import xarray as xr

    gx, gy = np.meshgrid(xs, ys)
    lon, lat = frame.to_lonlat(gx.ravel(), gy.ravel())
    return xr.Dataset(
        {k: (("y", "x"), v, a) for k, (v, a) in data.items()},
        coords={"x": ("x", xs, {"units": f"planning units ({frame.scale:g} m)"}),
                "y": ("y", ys, {"units": f"planning units ({frame.scale:g} m)"}),
                "lat": (("y", "x"), lat.reshape(gx.shape), {"units": "degrees_north"}),
                "lon": (("y", "x"), lon.reshape(gx.shape), {"units": "degrees_east"})},
        attrs={"crs": frame.proj4(), "scale": frame.scale, **attrs},
    )


def _write_nc(ds, path: Path) -> None:
    with atomic_path(path) as tmp:
        ds.to_netcdf(tmp, engine="netcdf4")


def run_truth(params: dict) -> None:
    """Stage truth: the sea-ice field on the planning grid -> ``truth.nc``."""
    ap = arctic_params(params)
    frame, pieces = _load_frame(ap), _load_pieces(ap)
    field = _ingest.open_field(_out(ap, "seaice.nc"))
    t = build_truth(field, frame, pieces, _reachable(ap, frame, pieces))
    ds = _grid_dataset(frame, t["xs"], t["ys"], {
        "sic": (t["sic"].astype(np.float32), {"units": "1", "long_name": "sea-ice concentration (truth)"}),
        "water": (t["water"].astype(np.int8), {"long_name": "1 where the cell centre is outside the land pieces"}),
        "reachable": (t["reachable"].astype(np.int8), {"long_name": "1 where in water connected to the start"}),
    }, {"source": field.attrs.get("source", ""), "variable": field.attrs.get("variable", ""),
        "date": field.attrs.get("date", ""), **{k: v for k, v in t["info"].items()}})
    _write_nc(ds, _out(ap, "truth.nc"))
    print(f"truth: {t['sic'].shape[1]}x{t['sic'].shape[0]} grid, {t['info']['n_water_cells']} water cells, "
          f"mean {t['info']['mean']:.3f}")


def run_gp(params: dict) -> None:
    """Stage gp: fit l, s2, noise by marginal likelihood -> ``metrics/gp.json``."""
    ap = arctic_params(params)
    frame, pieces = _load_frame(ap), _load_pieces(ap)
    field = _ingest.open_field(_out(ap, "seaice.nc"))
    g = ap["gp"]
    res = build_gp_fit(field, frame, pieces, int(g["n_points"]), int(g["n_restarts"]), int(ap["seed"]))
    res["source"] = field.attrs.get("source", "")
    res["date"] = field.attrs.get("date", "")
    write_json(_metrics(ap, "gp.json"), res)
    print(f"gp: l={res['lengthscale']:.3f} ({res['lengthscale_km']:.0f} km), s2={res['variance']:.4f}, "
          f"noise={res['noise_variance']:.2e} on {res['n_points']} cells in {res['fit_seconds']} s "
          f"(paper: l~1.8, s2~0.1, noise~0.01)")


def run_importance(params: dict) -> None:
    """Stage importance: I and its density -> ``importance.nc``; test points -> ``test_points.json``."""
    import xarray as xr

    ap = arctic_params(params)
    frame, pieces = _load_frame(ap), _load_pieces(ap)
    reach = _reachable(ap, frame, pieces)
    ip = ap["importance"]
    xs, ys = frame.grid()
    gx, gy = np.meshgrid(xs, ys)
    free = shapely.contains_xy(reach, gx, gy)
    raster = None
    if ip["raster"]:
        rp = _path(ip["raster"]) if Path(ip["raster"]).is_absolute() or _path(ip["raster"]).is_file() \
            else _data_dir(ap) / ip["raster"]
        if not rp.is_file():
            raise ArcticError(f"importance raster not found: {ip['raster']}")
        with xr.open_dataset(rp) as r:
            raster = r.load()
    res = build_importance(frame, free, ip, raster)
    m = int(ip["n_test_points"])
    if m < 1:
        raise ArcticError(f"arctic.importance.n_test_points must be >= 1, got {m}")
    pts = draw_test_points(res["density"], xs, ys, frame.grid_spacing, reach, m, int(ap["seed"]))
    ds = _grid_dataset(frame, xs, ys, {
        "importance": (res["importance"].astype(np.float32), {"long_name": "importance I (relative)"}),
        "density": (res["density"].astype(np.float32), {"long_name": "I normalised over free space",
                                                         "units": "1 / planning unit^2"}),
    }, {"importance_source": res["source"]})
    _write_nc(ds, _out(ap, "importance.nc"))
    lon, lat = frame.to_lonlat(pts[:, 0], pts[:, 1])
    write_json(_out(ap, "test_points.json"), {"points": pts.tolist(),
                                              "latlon": np.column_stack([lat, lon]).tolist(), "seed": int(ap["seed"])})
    print(f"importance: {res['source']}, {m} test points in free space")


def run_scenario(params: dict) -> None:
    """Stage scenario: assemble ``scenario.yaml`` from the previous stages' files."""
    from .scenario import save_scenario

    ap = arctic_params(params)
    frame, pieces = _load_frame(ap), _load_pieces(ap)
    paths = {k: _out(ap, f) for k, f in (("roadmap", "roadmap.json"), ("test_points", "test_points.json"))}
    paths["gp"] = _metrics(ap, "gp.json")
    for k, p in paths.items():
        if not p.is_file():
            raise ArcticError(f"{p} not found; run the arctic {k} stage first")
    rm, gp, tp = read_json(paths["roadmap"]), read_json(paths["gp"]), read_json(paths["test_points"])
    rel = lambda name: str(Path(ap["out_dir"]) / name)
    meta = {
        "truth_field": rel("truth.nc"), "importance_field": rel("importance.nc"),
        "obstacles_geojson": rel("obstacles.geojson"), "field_source": gp.get("source", ""),
        "field_date": gp.get("date", ""), "gp_prior_mean": float(gp["field_mean"]),
        "region": {k: ap["frame"][k] for k in ("lat_min", "lat_max", "lon_min", "lon_max")},
        "crs_input": frame.crs, "start_latlon": list(ap["roadmap"]["start"]),
        "goal_latlon": list(ap["roadmap"]["goal"]), "paper_piece_count": 90,
    }
    sc = build_scenario(frame, pieces, rm, gp, np.asarray(tp["points"], float), ap["scenario"], meta)
    save_scenario(sc, _out(ap, "scenario.yaml"))
    print(f"scenario: {_out(ap, 'scenario.yaml')} ({len(sc.obstacles)} obstacles, "
          f"{len(sc.graph.vertices)} vertices, budget {sc.budget:.3f})")


STAGES = ("ingest", "frame", "obstacles", "roadmap", "truth", "gp", "importance", "scenario")


def run_all(params: dict) -> dict:
    """Run every stage in order (ERA5 download first when selected); returns seconds per stage."""
    times = {}
    fns = {"era5": run_era5, **{s: globals()[f"run_{s}"] for s in STAGES}}
    order = (("era5",) if arctic_params(params)["ingest"]["source"] == "era5" else ()) + STAGES
    for s in order:
        t0 = time.perf_counter()
        fns[s](params)
        times[s] = round(time.perf_counter() - t0, 2)
    return times
