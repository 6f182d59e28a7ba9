"""DVC stages: thin commands over the planning core (``python -m pipeline stage NAME``).

Each stage reads ``params.yaml`` (merged over defaults), does its work through
the library modules and writes its outputs atomically.
"""
from __future__ import annotations

import importlib
import math
from pathlib import Path

import numpy as np

from .errors import PipelineError
from .config import merge_params
from .config import project_path as _path

__all__ = ["STAGES", "StageError", "run_stage", "run_benchmark_synthetic", "run_arctic_plan",
           "benchmark_params"]


class StageError(PipelineError, RuntimeError):
    """A stage cannot run with the given inputs."""


def benchmark_params(params: dict) -> tuple[dict, dict]:
    """Split params into (benchmark section with defaults, planner params with its overrides).

    The section's optional ``overrides`` mapping (e.g. ``{cmaes: {max_iter: 50}}``)
    is merged over the planner params for this stage only.
    """
    from .benchmark import DEFAULT_PARAMS

    bench = merge_params(DEFAULT_PARAMS, params.get("benchmark_synthetic", {}) or {}, "benchmark_synthetic.")
    planner = merge_params(params, bench.get("overrides", {}) or {})
    return bench, planner


def _win_counts(rows: list[dict], ours: str, methods: list[str]) -> dict:
    """Per-instance wins of ``ours`` (feasible and strictly lower J, or the other infeasible)."""
    by = {(r["instance"], r["method"]): r for r in rows}
    instances = sorted({r["instance"] for r in rows})
    out = {}
    for m in methods:
        if m == ours:
            continue
        wins = ties = losses = 0
        for k in instances:
            a, b = by.get((k, ours)), by.get((k, m))
            if a is None or b is None:
                continue
            if a["feasible"] and (not b["feasible"] or a["objective"] < b["objective"] - 1e-9):
                wins += 1
            elif a["feasible"] == b["feasible"] and abs(a["objective"] - b["objective"]) <= 1e-9:
                ties += 1
            else:
                losses += 1
        out[m] = {"wins": wins, "ties": ties, "losses": losses}
    return out


def _direct_panels(scenario, planner: dict, n_candidates: int, seed: int, spread_m: float = 0.15):
    """The paper's two-panel experiment: direct spline optimisation from two nearby
    initial guesses, one ending well, one in a poor local minimum.

    Candidate pairs are the straight start-goal guess with its interior control
    points shifted by ``+d`` and ``-d`` (d ~ N(0, spread_m^2) per coordinate,
    seeded); the pair whose verified objectives differ most is returned as
    ``((good_route, good_init_curve), (poor_route, poor_init_curve))``.
    """
    from .baselines import direct_ipopt_from
    from .planners import plan_result_to_route
    from .splines import evaluate_spline, straight_control_points

    cfg = planner["direct_ipopt"]
    n_control, degree = int(cfg["n_control"]), int(cfg["degree"])
    base = straight_control_points(scenario.start, scenario.goal, n_control, degree)
    rng = np.random.default_rng(seed)
    s = np.linspace(0.0, 1.0, 200)
    best, best_spread = None, -math.inf
    for _ in range(n_candidates):
        bump = rng.normal(scale=spread_m, size=(n_control - 2, 2))
        pair = []
        for sign in (1.0, -1.0):
            init = base.copy()
            init[1:-1] += sign * bump
            route = plan_result_to_route(
                scenario, "direct_ipopt", lambda sc, p, i=init: direct_ipopt_from(sc, p, i), planner)
            pair.append((route, evaluate_spline(init, degree, s)))
        spread = (abs(pair[0][0]["objective"] - pair[1][0]["objective"])
                  if pair[0][0]["feasible"] and pair[1][0]["feasible"] else -1.0)
        if best is None or spread > best_spread:
            best, best_spread = pair, spread
    good, poor = sorted(best, key=lambda t: t[0]["objective"])
    return good, poor


def _print_targets(t: dict) -> None:
    """One line per goal of the benchmark on stderr (the metrics file has them too)."""
    import sys

    lines = [f"lowest median objective: {'yes' if t['lowest_median_objective'] else 'NO'}"]
    lines += [f"speed-up over {m}: {v['measured']:.1f}x (goal {v['required']:g}x: {'met' if v['met'] else 'NOT met'})"
              for m, v in t["speedups"].items()]
    print("benchmark_synthetic goals:\n  " + "\n  ".join(lines), file=sys.stderr)


def run_benchmark_synthetic(params: dict) -> dict:
    """Stage ``benchmark_synthetic``: every method on every instance; tables, figures, metrics."""
    from . import figures, report
    from .benchmark import read_rows, run_pairs, synthetic_instance, write_rows
    from .io import write_json
    from .scenario import load_scenario, save_scenario

    bench, planner = benchmark_params(params)
    base = load_scenario(_path(bench["map"]))
    out_dir, rep_dir = _path(bench["out_dir"]), _path(bench["report_dir"])
    methods = list(bench["methods"])
    instances = [
        synthetic_instance(base, int(bench["seed"]) + k, n_test_points=int(bench["n_test_points"]),
                           n_measurements=int(bench["n_measurements"]),
                           min_separation=float(bench["min_separation"]))
        for k in range(int(bench["n_instances"]))
    ]
    for s in instances:
        save_scenario(s, out_dir / "scenarios" / f"{s.name}.yaml")
    rows = run_pairs(instances, methods, planner, out_dir, n_jobs=int(bench["n_jobs"]),
                     backend=bench["backend"], scheduler=bench["scheduler"], desc="benchmark_synthetic")
    write_rows(out_dir / "results.csv", rows)
    rows = read_rows(out_dir / "results.csv")

    paper = report.PAPER_SYNTHETIC
    summary = report.summarise(rows, methods, paper)
    report.write_table(summary, rep_dir / "summary",
                       caption=f"Synthetic cluttered map, {len(instances)} instances: objective over "
                               f"verified routes, runtime over all runs; paper medians beside ours.")
    result = {"n_instances": len(instances), "methods": {r["method"]: r for r in summary}}
    if "hierarchical" in methods and len(methods) > 1:
        rat = report.ratios(summary, "hierarchical", paper)
        report.write_table(rat, rep_dir / "ratios",
                           caption="Hierarchical / baseline: ratio of medians (objective, runtime).")
        result["ratios"] = {r["baseline"]: r for r in rat}
        result["wins"] = _win_counts(rows, "hierarchical", methods)
        wins = [{"baseline": m, **w} for m, w in result["wins"].items()]
        report.write_table(wins, rep_dir / "wins", caption="Per-instance wins of hierarchical.")
        targets = {m: float(x) for m, x in (bench["speedup_targets"] or {}).items()}
        result["targets"] = report.check_targets(summary, rat, targets)
        _print_targets(result["targets"])

    figures.boxplots(rows, methods, rep_dir / "boxplots")
    k = int(bench["figure_instance"]) % len(instances)
    from .routes import read_route
    shown = {r["method"]: read_route(r["route_file"]) for r in rows if r["instance"] == k and r["route_file"]}
    figures.routes_figure(instances[k], shown, rep_dir / "routes_instance")
    if "direct_ipopt" in methods:
        good, poor = _direct_panels(instances[k], planner, int(bench["direct_candidates"]),
                                    int(bench["seed"]))
        figures.two_panel_figure(
            instances[k],
            [(good[0], good[1], "Direct spline: good initial guess"),
             (poor[0], poor[1], "Nearby initial guess: poor local minimum")],
            rep_dir / "direct_spline_local_minima")
        result["direct_spline_figure"] = {"good_objective": good[0]["objective"],
                                          "poor_objective": poor[0]["objective"]}
    write_json(_path(bench["metrics"]), result)
    return result


#: Defaults of the ``arctic_plan`` params section.
ARCTIC_PLAN_DEFAULTS: dict = {
    "scenario": "data/processed/arctic/scenario.yaml",
    "methods": ["hierarchical", "graph", "direct_ipopt", "cmaes"],
    "n_jobs": 2,
    "backend": "loky",
    "out_dir": "data/processed/arctic/routes",
    "report_dir": "reports/arctic",
    "metrics": "metrics/arctic_plan.json",
    "overrides": {},
}


def run_arctic_plan(params: dict) -> dict:
    """Stage ``arctic_plan``: every method on the Arctic scenario.

    Writes each route (JSON, and GeoJSON in lon/lat), a table of objective,
    runtime, feasibility and reconstruction RMSE of the truth field, the map
    figure and ``metrics/arctic_plan.json``.
    """
    import xarray as xr

    from . import figures, report
    from .benchmark import run_pairs
    from .config import data_dir
    from .evaluation import reconstruction_errors
    from .io import write_json
    from .routes import read_route, route_to_geojson
    from .scenario import load_scenario

    cfg = merge_params(ARCTIC_PLAN_DEFAULTS, params.get("arctic_plan", {}) or {}, "arctic_plan.")
    planner = merge_params(params, cfg.get("overrides", {}) or {})
    scen_path = _path(cfg["scenario"])
    if not scen_path.is_file():
        raise StageError(f"{scen_path} not found; run the arctic stages first (dvc repro arctic_scenario)")
    scenario = load_scenario(scen_path)
    truth_path = _path(scenario.meta.get("truth_field", "data/processed/arctic/truth.nc"))
    if not truth_path.is_file():
        raise StageError(f"truth field {truth_path} not found; run the arctic_truth stage first")
    out_dir, rep_dir = _path(cfg["out_dir"]), _path(cfg["report_dir"])
    methods = list(cfg["methods"])
    rows = run_pairs([scenario], methods, planner, out_dir, n_jobs=int(cfg["n_jobs"]),
                     backend=cfg["backend"], desc="arctic_plan")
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
    write_json(_path(cfg["metrics"]), result)
    return result


#: Stage name -> "module:function"; each function takes the params mapping.
STAGES = {
    "benchmark_synthetic": "pipeline.stages:run_benchmark_synthetic",
    "arctic_era5": "pipeline.arctic:run_era5",
    "arctic_ingest": "pipeline.arctic:run_ingest",
    "arctic_frame": "pipeline.arctic:run_frame",
    "arctic_obstacles": "pipeline.arctic:run_obstacles",
    "arctic_roadmap": "pipeline.arctic:run_roadmap",
    "arctic_truth": "pipeline.arctic:run_truth",
    "arctic_gp": "pipeline.arctic:run_gp",
    "arctic_importance": "pipeline.arctic:run_importance",
    "arctic_scenario": "pipeline.arctic:run_scenario",
    "arctic_plan": "pipeline.stages:run_arctic_plan",
}


def run_stage(name: str, params: dict):
    """Run stage ``name`` with ``params``."""
    if name not in STAGES:
        raise StageError(f"unknown stage {name!r}; choose one of {sorted(STAGES)}")
    mod, fn = STAGES[name].split(":")
    return getattr(importlib.import_module(mod), fn)(params)
