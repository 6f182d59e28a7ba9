"""Stage ``arctic_plan``: every method on the Arctic scenario at every budget of ``arctic_plan.budgets``.

Per budget and method: the verified route (JSON and lon/lat GeoJSON), the
simulated cruise and its errors (RMSE at the test points, importance-weighted
RMSE over the grid, posterior trace, length, runtime, verified), cruise-plan
files (GeoJSON, GPX, CSV) for every verified route; then the estimation table,
the maps and ``metrics/arctic_plan.json`` keyed by budget and method.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..core.io import atomic_write_text, write_json
from ..core.paths import project_path as _path
from .errors import StageError
from .params import Params

__all__ = ["run_arctic_plan", "cruise_settings", "load_budget_scenarios", "load_fields", "evaluate_rows"]


def cruise_settings(params: Params) -> tuple[float, str]:
    """Ship speed (knots, ``vessel.speed_knots``) and departure (ISO 8601, ``arctic_plan.departure``)."""
    return params.vessel.speed_knots, params.arctic_plan.departure


def load_budget_scenarios(stage: str, scenario_file: str, budgets) -> tuple:
    """``(scenario, one copy per plannable budget, {budget: why skipped})`` for ``stage``;
    a :class:`~pipeline.stages.errors.StageError` when the scenario file is missing or no budget can be planned."""
    from ..core.scenario import load_scenario
    from ..experiments.budgets import budget_scenarios

    scen_path = _path(scenario_file)
    if not scen_path.is_file():
        raise StageError(f"{scen_path} not found; run the arctic stages first (dvc repro arctic_scenario)")
    scenario = load_scenario(scen_path)
    scens, skipped = budget_scenarios(scenario, list(budgets))
    for b, msg in skipped.items():
        print(f"{stage}: skipping budget {b}: {msg}")
    if not scens:
        raise StageError(f"no budget of {stage}.budgets can be planned: " + "; ".join(skipped.values()))
    return scenario, scens, skipped


def load_fields(scenario):
    """The truth field (:class:`~pipeline.core.reconstruction.GridField`) and the importance array on its grid."""
    import xarray as xr

    from ..core.reconstruction import GridField

    truth_path = _path(scenario.meta.get("truth_field", "data/processed/arctic/truth.nc"))
    imp_path = _path(scenario.meta.get("importance_field", "data/processed/arctic/importance.nc"))
    for p, st in ((truth_path, "arctic_truth"), (imp_path, "arctic_importance")):
        if not p.is_file():
            raise StageError(f"{p} not found; run the {st} stage first")
    with xr.open_dataset(truth_path) as ds:
        water = ds["water"].values == 1 if "water" in ds else None
        truth = GridField.from_arrays(ds["x"].values, ds["y"].values, ds["sic"].values, water)
        attrs = dict(ds.attrs)
    with xr.open_dataset(imp_path) as ds:
        if not (np.allclose(ds["x"].values, truth.x) and np.allclose(ds["y"].values, truth.y)):
            raise StageError(f"{imp_path} is not on the grid of {truth_path}")
        importance = ds["importance"].values.astype(float)
    return truth, importance, attrs


def evaluate_rows(rows: list[dict], scenarios: dict, truth, importance, *, prior_mean: float,
                  noise_seed: int) -> tuple[dict, dict, dict]:
    """Metrics per (budget, method), routes and reconstructions, from the planner rows.

    Returns ``(results, routes, recons)`` keyed ``[budget_label][method]``.
    """
    from ..core.reconstruction import evaluate_reconstruction
    from ..core.routes import read_route

    results: dict = {}
    routes: dict = {}
    recons: dict = {}
    for r in rows:
        b, m = r["budget_label"], r["method"]
        sc = scenarios[b]
        row = {"budget": float(sc.budget), "budget_km": sc.budget * sc.scale / 1e3, "method": m,
               "objective": r["objective"], "runtime_s": r["runtime_s"],
               "length_km": r["length"] * sc.scale / 1e3 if np.isfinite(r["length"]) else math.nan,
               "feasible": bool(r["feasible"]), "status": r["status"], "violations": r.get("violations", ""),
               "worker_peak_rss_mb": r.get("worker_peak_rss_mb", math.nan)}
        if r["route_file"]:
            route = read_route(r["route_file"])
            routes.setdefault(b, {})[m] = route
            rec = evaluate_reconstruction(sc.kernel, np.asarray(route["measurements"]), sc.test_points, truth,
                                          importance, prior_mean=prior_mean, seed=noise_seed)
            recons.setdefault(b, {})[m] = rec
            row.update(rec.metrics)
            row.update(_far_field_shares(rec, np.asarray(route["measurements"]), 2.0 * sc.kernel.lengthscale))
        results.setdefault(b, {})[m] = row
    return results, routes, recons


def _far_field_shares(rec, measurements: np.ndarray, radius: float) -> dict:
    """Shares of the importance weight and of the weighted squared error on water cells farther
    than ``radius`` (planning units) from every measurement: what no route of this kernel sees."""
    from scipy.spatial import cKDTree

    far = cKDTree(measurements).query(rec.grid_xy)[0] > radius
    err = rec.weighted_sq_error
    return {"far_radius": float(radius), "far_weight_share": float(rec.weights[far].sum()),
            "far_error_share": float(err[far].sum() / err.sum()) if err.sum() > 0 else 0.0}


def _write_cruise_files(routes: dict, scenarios: dict, cruise_dir: Path, speed: float, departure: str) -> list[str]:
    from ..reporting.export import EXPORT_FORMATS, export_route

    files = []
    for b, by_method in routes.items():
        for m, route in by_method.items():
            if not route["feasible"]:
                continue
            for fmt, ext in EXPORT_FORMATS.items():
                p = cruise_dir / f"{scenarios[b].name}__{m}{ext}"
                atomic_write_text(p, export_route(route, scenarios[b], fmt, speed_knots=speed, departure=departure))
                files.append(str(p.relative_to(_path("."))) if p.is_relative_to(_path(".")) else str(p))
    return files


def _figures(scenario, scenarios, routes, recons, truth, importance, fig_dir: Path, cartopy_dir,
             low: str, high: str, attrs: dict) -> dict:
    from ..reporting import arctic_figures as af

    figs: dict = {}
    x, y = truth.x, truth.y
    km = scenario.scale / 1e3
    imp = np.where(truth.water, importance, np.nan)
    figs["importance"] = af.importance_map(scenario, x, y, imp, fig_dir / "importance", cartopy_dir=cartopy_dir)
    product = attrs.get("source", scenario.meta.get("field_source", ""))
    date = attrs.get("date", scenario.meta.get("field_date", ""))
    figs["truth"] = af.truth_map(scenario, x, y, np.where(truth.water, truth.values, np.nan), fig_dir / "truth",
                                 cartopy_dir=cartopy_dir, title=f"Truth: {product.split('_')[0]} sea ice, {date}")
    figs["decomposition"] = af.decomposition_map(scenario, fig_dir / "decomposition", cartopy_dir=cartopy_dir,
                                                 paper_count=scenario.meta.get("paper_piece_count"))
    graph_route = routes.get(low, {}).get("graph")
    figs["roadmap"] = af.roadmap_map(scenarios.get(low, scenario), graph_route, fig_dir / "roadmap",
                                     cartopy_dir=cartopy_dir,
                                     title=f"Roadmap and optimal graph path (budget {float(low) * km:.0f} km)")
    hier = [m for m in dict.fromkeys(m for b in routes.values() for m in b) if m.startswith("hierarchical")]
    err_panels = []
    for b, level in ((low, "low"), (high, "high")):
        for m in hier:
            rec, route = recons.get(b, {}).get(m), routes.get(b, {}).get(m)
            if rec is None:
                continue
            sc = scenarios[b]
            figs[f"plan_B{b}_{m}"] = af.plan_map(
                sc, route, x, y, rec.to_grid(rec.mean, truth), fig_dir / f"plan_B{b}_{m}", cartopy_dir=cartopy_dir,
                title=f"{m}, {level} budget {sc.budget * km:.0f} km: wRMSE {rec.metrics['weighted_rmse']:.3f}")
            if m == "hierarchical":
                err_panels.append((f"{level} budget {sc.budget * km:.0f} km (wRMSE "
                                   f"{rec.metrics['weighted_rmse']:.3f})", rec.to_grid(rec.weighted_sq_error, truth)))
        if b == high:
            break
    if err_panels:
        figs["error_maps"] = af.error_maps(scenario, x, y, err_panels, fig_dir / "error_maps", cartopy_dir=cartopy_dir)
    base = [(f"budget {scenarios[b].budget * km:.0f} km", {m: r for m, r in rs.items() if not m.startswith("hierarchical")})
            for b, rs in routes.items()]
    base = [(t, rs) for t, rs in base if rs]
    if base:
        figs["baselines"] = af.baselines_map(scenario, base, fig_dir / "baselines", cartopy_dir=cartopy_dir)
    return {k: [str(p) for p in v] for k, v in figs.items()}


def run_arctic_plan(params: Params) -> dict:
    """Stage ``arctic_plan`` (see the module docstring)."""
    from ..experiments.budgets import budget_label, plan_budgets
    from ..reporting import tables as report
    from .params import data_dir
    from .resources import measure_stage

    with measure_stage("arctic_plan") as res:
        cfg = params.arctic_plan
        planner = params.planner().with_overrides(cfg.overrides)
        scenario, scens, skipped = load_budget_scenarios("arctic_plan", cfg.scenario, cfg.budgets)
        truth, importance, attrs = load_fields(scenario)
        by_label = {budget_label(s.budget): s for s in scens}
        out_dir, rep_dir = _path(cfg.out_dir), _path(cfg.report_dir)
        methods = list(cfg.methods)
        rows = plan_budgets(scens, methods, planner, out_dir, n_jobs=cfg.n_jobs,
                            backend=cfg.backend, desc="arctic_plan")
        prior = float(scenario.meta.get("gp_prior_mean", np.nanmean(truth.values[truth.water])))
        results, routes, recons = evaluate_rows(rows, by_label, truth, importance, prior_mean=prior,
                                                noise_seed=cfg.noise_seed)
        from ..reporting.export import route_to_geojson

        from ..core.scenario import save_scenario

        for b, sc in by_label.items():      # each budget's scenario, so `pipeline verify/export` can re-check
            save_scenario(sc, out_dir / "scenarios" / f"{sc.name}.yaml")
        for b, rs in routes.items():
            for m, route in rs.items():
                write_json(out_dir / "routes" / f"{by_label[b].name}__{m}.geojson", route_to_geojson(route, by_label[b]))
        speed, departure = cruise_settings(params)
        cruise = _write_cruise_files(routes, by_label, rep_dir / "cruise_plans", speed, departure)
        labels = sorted(by_label, key=float)
        low, high = labels[0], labels[-1]
        levels = {low: "low", high: "high"} if len(labels) > 1 else {low: "low"}
        table = report.arctic_estimation_rows(results, levels)
        product = attrs.get("source", scenario.meta.get("field_source", ""))
        date = attrs.get("date", scenario.meta.get("field_date", ""))
        caption = (f"Arctic estimation performance per budget and method. Ours: {product} sea-ice concentration "
                   f"of {date}, GP prior mean {prior:.3f} (constant). Paper: ERA5 sea ice, April 2025, at 4,000 "
                   f"and 6,500 km (hierarchical only). The fields differ (product, season, grid), so only the "
                   f"trends are comparable.")
        tables = [str(p) for p in report.write_table(table, rep_dir / "estimation", caption=caption)]
        cdir = data_dir(params) / "cartopy"
        figs = _figures(scenario, by_label, routes, recons, truth, importance, rep_dir / "figures",
                        cdir if cdir.is_dir() else None, low, high, attrs)
        hier = results.get(high, {}).get("hierarchical", {}), results.get(low, {}).get("hierarchical", {})
        check = None
        if len(labels) > 1 and "weighted_rmse" in hier[0] and "weighted_rmse" in hier[1]:
            check = {"low_budget": low, "high_budget": high, "low_weighted_rmse": hier[1]["weighted_rmse"],
                     "high_weighted_rmse": hier[0]["weighted_rmse"],
                     "high_lower": bool(hier[0]["weighted_rmse"] < hier[1]["weighted_rmse"])}
    result = {
        "scenario": scenario.name, "budgets": results, "skipped_budgets": skipped,
        "budget_unit_km": scenario.scale / 1e3, "low_budget": low, "high_budget": high,
        "hierarchical_high_vs_low": check, "prior_mean": prior, "noise_seed": cfg.noise_seed,
        "ship_speed_knots": speed, "departure": departure, "field_source": product, "field_date": date,
        "tables": tables, "figures": figs, "cruise_plans": cruise, "resources": res,
    }
    write_json(_path(cfg.metrics), result)
    for b in labels:
        for m, r in results[b].items():
            print(f"arctic_plan: B={b} {m:14s} J={r['objective']:.4f} wRMSE={r.get('weighted_rmse', math.nan):.4f} "
                  f"RMSE(test)={r.get('rmse_test_points', math.nan):.4f} {r['runtime_s']:.1f}s "
                  f"{'verified' if r['feasible'] else 'INFEASIBLE ' + str(r['violations'])}")
    return result
