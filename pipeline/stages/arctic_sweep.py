"""Stage ``arctic_sweep``: hierarchical and graph on one case and setting over a longer list of budgets;
weighted RMSE (mean over the simulated cruises of ``arctic_plan.n_cruises`` seeds) and J against the budget.

Runs on the same parallel backend as the benchmark
(:func:`pipeline.experiments.runner.run_pairs`: joblib processes or Dask);
writes ``sweep.csv`` (the curve ``dvc plots show`` draws), ``sweep.json``, the
figure and ``metrics/arctic_sweep.json``.
"""
from __future__ import annotations

import csv
import io
import math

import numpy as np

from ..core.io import atomic_write_text, write_json
from ..core.paths import project_path as _path
from .params import Params

__all__ = ["run_arctic_sweep", "SWEEP_FIELDS"]


SWEEP_FIELDS = ["budget", "budget_km", "method", "weighted_rmse", "rmse_test_points", "objective", "length_km",
                "runtime_s", "feasible", "status"]


def run_arctic_sweep(params: Params) -> dict:
    """Stage ``arctic_sweep`` (see the module docstring)."""
    from ..core.io import read_json
    from ..core.routes import read_route
    from ..experiments.budgets import budget_label
    from ..experiments.cruises import cruise_seeds, evaluate_routes
    from ..experiments.runner import run_pairs
    from ..reporting.arctic_figures import sweep_figure
    from .arctic_paths import scenario_path, shared_path
    from .arctic_plan import load_budget_scenarios, load_map_setup
    from .resources import measure_stage

    with measure_stage("arctic_sweep") as res:
        cfg = params.arctic_sweep
        planner = params.planner().with_overrides(cfg.overrides)
        scenario, scens, skipped = load_budget_scenarios(
            "arctic_sweep", scenario_path(params.arctic, cfg.case, cfg.setting), cfg.budgets)
        setup, _ = load_map_setup(scenario)
        rows = run_pairs(scens, list(cfg.methods), planner, _path(cfg.out_dir), n_jobs=cfg.n_jobs,
                         backend=cfg.backend, scheduler=cfg.scheduler, desc="arctic_sweep")
        tp = np.asarray(read_json(shared_path(params.arctic, "test_points.json"))["points"], float)
        by_label = {budget_label(s.budget): s for s in scens}
        routes = {(budget_label(r["budget"]), r["method"]): read_route(r["route_file"]) for r in rows if r["route_file"]}
        errors = evaluate_routes(routes, {k: by_label[k[0]].kernel for k in routes}, {k: tp for k in routes},
                                 setup, cruise_seeds(params.arctic_plan.noise_seed, params.arctic_plan.n_cruises))
        km = scenario.scale / 1e3
        results = {}
        for r in rows:
            b = budget_label(r["budget"])
            e = errors.get((b, r["method"]))
            results.setdefault(b, {})[r["method"]] = {
                "budget": r["budget"], "budget_km": r["budget"] * km, "method": r["method"],
                "weighted_rmse": float(e.weighted_rmse.mean()) if e else math.nan,
                "rmse_test_points": float(e.rmse_test_points.mean()) if e else math.nan,
                "objective": r["objective"], "length_km": r["length"] * km, "runtime_s": r["runtime_s"],
                "feasible": bool(r["feasible"]), "status": r["status"]}
        prior = setup.prior_mean
        flat = [{k: r.get(k, math.nan) for k in SWEEP_FIELDS} for b in results.values() for r in b.values()]
        flat.sort(key=lambda r: (r["method"], r["budget"]))
        rep = _path(cfg.report_dir)
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=SWEEP_FIELDS, lineterminator="\n")
        w.writeheader()
        w.writerows(flat)
        atomic_write_text(rep / "sweep.csv", buf.getvalue())
        # wide form for `dvc plots show`: one column per (method, quantity)
        meths = list(cfg.methods)
        wide = {}
        for r in flat:
            row = wide.setdefault(r["budget"], {"budget_km": r["budget_km"]})
            row[f"{r['method']}_weighted_rmse"] = r["weighted_rmse"]
            row[f"{r['method']}_J"] = r["objective"]
        cols = ["budget_km"] + [f"{m}_weighted_rmse" for m in meths] + [f"{m}_J" for m in meths]
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=cols, lineterminator="\n", extrasaction="ignore")
        w.writeheader()
        w.writerows(wide[b] for b in sorted(wide))
        atomic_write_text(rep / "sweep_plot.csv", buf.getvalue())
        write_json(rep / "sweep.json", flat)
        figs = [str(p) for p in sweep_figure(flat, rep / "sweep", methods=list(cfg.methods))]
    result = {"scenario": scenario.name, "case": cfg.case, "setting": cfg.setting, "budgets": results,
              "skipped_budgets": skipped, "prior_mean": prior, "prior_weighted_rmse": setup.prior_weighted_rmse,
              "n_cruises": params.arctic_plan.n_cruises,
              "figure": figs, "table": str(rep / "sweep.csv"), "resources": res}
    write_json(_path(cfg.metrics), result)
    for r in flat:
        print(f"arctic_sweep: B={r['budget']:g} {r['method']:12s} J={r['objective']:.4f} "
              f"wRMSE={r['weighted_rmse']:.4f} {'verified' if r['feasible'] else 'INFEASIBLE'}")
    return result
