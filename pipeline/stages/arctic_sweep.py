"""Stage ``arctic_sweep``: hierarchical and graph over a longer list of budgets; weighted RMSE and J vs budget.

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
    from ..experiments.budgets import budget_label
    from ..experiments.runner import run_pairs
    from ..reporting.arctic_figures import sweep_figure
    from .arctic_plan import evaluate_rows, load_budget_scenarios, load_fields
    from .resources import measure_stage

    with measure_stage("arctic_sweep") as res:
        cfg = params.arctic_sweep
        planner = params.planner().with_overrides(cfg.overrides)
        scenario, scens, skipped = load_budget_scenarios("arctic_sweep", cfg.scenario, cfg.budgets)
        truth, importance, _ = load_fields(scenario)
        rows = run_pairs(scens, list(cfg.methods), planner, _path(cfg.out_dir), n_jobs=cfg.n_jobs,
                         backend=cfg.backend, scheduler=cfg.scheduler, desc="arctic_sweep")
        for r in rows:
            r["budget_label"] = budget_label(r["budget"])
        prior = float(scenario.meta.get("gp_prior_mean", np.nanmean(truth.values[truth.water])))
        results, _, _ = evaluate_rows(rows, {budget_label(s.budget): s for s in scens}, truth, importance,
                                      prior_mean=prior, noise_seed=params.arctic_plan.noise_seed)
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
    result = {"scenario": scenario.name, "budgets": results, "skipped_budgets": skipped, "prior_mean": prior,
              "figure": figs, "table": str(rep / "sweep.csv"), "resources": res}
    write_json(_path(cfg.metrics), result)
    for r in flat:
        print(f"arctic_sweep: B={r['budget']:g} {r['method']:12s} J={r['objective']:.4f} "
              f"wRMSE={r['weighted_rmse']:.4f} {'verified' if r['feasible'] else 'INFEASIBLE'}")
    return result
