"""Stage ``arctic_plan``: every method on the Arctic scenario; routes, tables, map, metrics."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..core.io import write_json
from ..core.paths import project_path as _path
from .params import Params
from .errors import StageError

__all__ = ["run_arctic_plan"]


def run_arctic_plan(params: Params) -> dict:
    """Stage ``arctic_plan``: every method on the Arctic scenario.

    Writes each route (JSON, and GeoJSON in lon/lat), a table of objective,
    runtime, feasibility and reconstruction RMSE of the truth field, the map
    figure and ``metrics/arctic_plan.json``.
    """
    import xarray as xr

    from ..reporting import figures, tables as report
    from ..experiments.runner import run_pairs
    from .params import data_dir
    from ..core.evaluation import reconstruction_errors
    from ..core.routes import read_route
    from ..reporting.export import route_to_geojson
    from ..core.scenario import load_scenario

    cfg = params.arctic_plan
    planner = params.planner().with_overrides(cfg.overrides)
    scen_path = _path(cfg.scenario)
    if not scen_path.is_file():
        raise StageError(f"{scen_path} not found; run the arctic stages first (dvc repro arctic_scenario)")
    scenario = load_scenario(scen_path)
    truth_path = _path(scenario.meta.get("truth_field", "data/processed/arctic/truth.nc"))
    if not truth_path.is_file():
        raise StageError(f"truth field {truth_path} not found; run the arctic_truth stage first")
    out_dir, rep_dir = _path(cfg.out_dir), _path(cfg.report_dir)
    methods = list(cfg.methods)
    rows = run_pairs([scenario], methods, planner, out_dir, n_jobs=cfg.n_jobs,
                     backend=cfg.backend, desc="arctic_plan")
    with xr.open_dataset(truth_path) as ds:
        field = ds["sic"].load()
    gx, gy = np.meshgrid(field["x"].values, field["y"].values)
    xy, vals = np.column_stack([gx.ravel(), gy.ravel()]), field.values.ravel().astype(float)
    prior = float(scenario.meta.get("gp_prior_mean", np.nanmean(vals)))
    table, routes = [], {}
    for r in rows:
        row = {"method": r["method"], "objective": r["objective"], "runtime_s": r["runtime_s"],
               "length_km": r["length"] * scenario.scale / 1e3 if np.isfinite(r["length"]) else np.nan,
               "budget_km": scenario.budget * scenario.scale / 1e3, "feasible": r["feasible"],
               "status": r["status"]}
        if r["route_file"]:
            route = read_route(r["route_file"])
            routes[r["method"]] = route
            write_json(Path(r["route_file"]).with_suffix(".geojson"), route_to_geojson(route, scenario))
            row.update(reconstruction_errors(scenario, np.asarray(route["measurements"]), xy, vals, prior))
        table.append(row)
    keys = list(dict.fromkeys(k for row in table for k in row))
    table = [{k: row.get(k, math.nan) for k in keys} for row in table]
    report.write_table(table, rep_dir / "summary",
                       caption=f"Arctic case study ({scenario.meta.get('field_source', '')} "
                               f"{scenario.meta.get('field_date', '')}): objective, runtime and "
                               f"reconstruction RMSE of sea-ice fraction.")
    cdir = data_dir(params) / "cartopy"
    figures.arctic_figure(scenario, routes, field, rep_dir / "routes_map",
                          cartopy_dir=cdir if cdir.is_dir() else None,
                          title=f"Canadian Arctic Archipelago, sea ice {scenario.meta.get('field_date', '')}")
    result = {"scenario": scenario.name, "methods": {row["method"]: row for row in table}}
    write_json(_path(cfg.metrics), result)
    return result
