"""The ``arctic:`` block of params.yaml: defaults and the one merge of a user's block over them."""
from __future__ import annotations

import copy

from ..core.errors import PipelineError

__all__ = ["ArcticError", "DEFAULT_PARAMS", "arctic_params"]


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
