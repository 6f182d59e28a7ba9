"""Stage ``arctic_ice_plan``: the same budgets with and without the vessel's ice limit.

For every budget of ``arctic_ice.budgets`` (planning units, 100 km) and method,
plans on the land-only scenario of ``arctic_ice.case`` / ``setting`` and on the
ice-limited one (``<ice_dir>/scenario_ice.yaml``), and reports J, the
importance-weighted RMSE of the GP map (mean over the ``arctic_plan.n_cruises``
simulated cruises of :mod:`pipeline.core.reconstruction`, the one reconstruction),
length, runtime and the verifier's verdict; every route, with or
without ice, is also checked against the no-go ice raster, so the table says
whether the land-only route would have entered ice the ship may not enter.
Writes the routes with the scenario of each budget (``scenario__B40__ice.yaml``, so
``pipeline verify`` can re-check them), ``reports/arctic_ice/ice_vs_land.{csv,md,tex}``, a map and
``metrics/arctic_ice_plan.json``. A budget shorter than any water path is a row
with the planner's one-line reason, not a crash.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..core.errors import PipelineError
from ..core.io import write_json
from ..core.paths import project_path as _path
from .errors import StageError
from .params import Params

__all__ = ["run_arctic_ice_plan"]


def run_arctic_ice_plan(params: Params) -> dict:
    from ..core.ice_check import route_ice_check
    from ..core.routes import write_route
    from ..experiments.cruises import cruise_seeds
    from ..core.scenario import load_scenario, save_scenario
    from ..planning.registry import plan
    from ..reporting import tables
    from ..reporting.ice_map import ice_map_figure

    from .arctic_paths import scenario_path
    from .arctic_plan import load_map_setup

    cfg = params.arctic_ice
    planner = params.planner()
    paths = {"land only": scenario_path(params.arctic, cfg.case, cfg.setting),
             "ice-limited": _path(cfg.ice_dir) / "scenario_ice.yaml"}
    for p in paths.values():
        if not p.is_file():
            raise StageError(f"{p} not found; run the arctic stages first (dvc repro arctic_ice)")
    scen = {k: load_scenario(p) for k, p in paths.items()}
    spec = scen["ice-limited"].meta.get("ice_check")
    if spec is None:
        raise StageError(f"{paths['ice-limited']} has no meta.ice_check; it is not an ice-limited scenario")
    out_dir = _path(cfg.out_dir)
    wrmse = _wrmse_fn(scen["land only"], load_map_setup(scen["land only"])[0],
                      cruise_seeds(params.arctic_plan.noise_seed, params.arctic_plan.n_cruises))
    rows, routes = [], {}
    km = scen["land only"].scale / 1e3
    for budget in cfg.budgets:
        for method in cfg.methods:
            for variant, sc in scen.items():
                s = dataclasses.replace(sc, budget=float(budget))
                row = {"budget": float(budget), "budget_km": float(budget) * km, "method": method,
                       "variant": variant}
                try:
                    r = plan(s, method, planner)
                except PipelineError as exc:
                    row.update(objective=math.nan, wrmse=math.nan, length_km=math.nan, runtime_s=math.nan,
                               verified=False, enters_nogo_ice=None, max_sic_on_route=math.nan,
                               status=f"error: {exc}")
                    rows.append(row)
                    print(f"arctic_ice_plan: {variant} budget {budget:g} {method}: {exc}")
                    continue
                ice = route_ice_check(spec, np.asarray(r["path"]))
                tag = f"B{budget:g}__{'ice' if variant == 'ice-limited' else 'land'}"
                name = f"{method}__{tag}"
                write_route(out_dir / f"{name}.json", r)
                save_scenario(s, out_dir / f"scenario__{tag}.yaml")    # so the route can be re-verified
                routes[f"{method} B={budget:g} {'ice' if variant == 'ice-limited' else 'land only'}"] = r
                row.update(objective=r["objective"], wrmse=wrmse(np.asarray(r["measurements"])),
                           length_km=r["length"] * km, runtime_s=r["runtime_s"],
                           verified=bool(r["feasible"]), enters_nogo_ice=not ice["ok"],
                           max_sic_on_route=ice["max_concentration_on_route"], status=r["status"])
                rows.append(row)
                print(f"arctic_ice_plan: {variant:11s} B={budget:g} {method}: J={r['objective']:.4f} "
                      f"wRMSE={row['wrmse']:.4f} "
                      f"length {row['length_km']:.0f} km, {r['runtime_s']:.2f} s, verified {r['feasible']}, "
                      f"enters no-go ice {not ice['ok']}")
    rep = _path(cfg.report_dir)
    lim = spec["limit"]
    tables.write_table(rows, rep / "ice_vs_land",
                       caption=f"Hierarchical routes with and without the vessel's ice limit "
                               f"(concentration > {lim:g} and a "
                               f"{scen['ice-limited'].meta.get('vessel', {}).get('buffer_km', '?')} km buffer no-go); "
                               f"budgets in 100 km units.")
    from ..core.ice_check import nogo_cells

    xs, ys, sic, water, unknown = _raster(spec)
    ice_pieces = [o.vertices for o in scen["ice-limited"].obstacles[scen["ice-limited"].meta["land_piece_count"]:]]
    land = [o.vertices for o in scen["land only"].obstacles]
    ice_map_figure(scen["ice-limited"], land, ice_pieces,
                   (xs, ys, sic, nogo_cells(sic, water, unknown, lim, spec.get("unknown_is_nogo", True))),
                   rep / "ice_vs_land_map", routes=routes,
                   title=f"Hierarchical routes, land only (dashed) vs ice-limited (solid), limit {lim:g}")
    result = {"limit": lim, "case": cfg.case, "setting": cfg.setting, "n_cruises": params.arctic_plan.n_cruises,
              "rows": rows}
    write_json(_path(cfg.metrics), result)
    return result


def _wrmse_fn(sc, setup, seeds):
    """Mean importance-weighted RMSE over the simulated cruises of a route's measurements (n, 2)."""
    from ..core.reconstruction import repeated_cruises

    return lambda m: float(repeated_cruises(setup, sc.kernel, m, sc.test_points, seeds).weighted_rmse.mean())


def _raster(spec):
    from ..core.ice_check import load_nogo_raster

    return load_nogo_raster(spec)
