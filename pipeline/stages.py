"""DVC stages: thin commands over the planning core (``python -m pipeline stage NAME``).

Each stage reads ``params.yaml`` (merged over defaults), does its work through
the library modules and writes its outputs atomically.
"""
from __future__ import annotations

import dataclasses
import importlib
import math
from pathlib import Path

import numpy as np

from .config import PROJECT_ROOT, merge_params

__all__ = ["STAGES", "StageError", "run_stage", "run_benchmark_synthetic", "benchmark_params"]


class StageError(RuntimeError):
    """A stage cannot run with the given inputs."""


def _path(p: str | Path) -> Path:
    p = Path(p)
    return p if p.is_absolute() else PROJECT_ROOT / p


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


def _direct_panels(scenario, planner: dict, n_candidates: int, seed: int):
    """Two nearby initial guesses for the direct spline method, the one pair whose
    results differ most: (good route, good init), (poor route, poor init)."""
    from .baselines import direct_ipopt_from, straight_control_points
    from .planners import plan_result_to_route

    rng = np.random.default_rng(seed)
    base = straight_control_points(scenario, planner)
    trials = []
    for _ in range(n_candidates):
        bump = rng.normal(size=(base.shape[0] - 2, 2)) * 0.15
        for sign in (+1.0, -1.0):
            init = base.copy()
            init[1:-1] += sign * bump
            route = plan_result_to_route(scenario, "direct_ipopt", lambda s, p, i=init: direct_ipopt_from(s, p, i), planner)
            trials.append((route, init, sign))
    pairs = [(trials[i], trials[i + 1]) for i in range(0, len(trials), 2)]
    def spread(p):
        a, b = p
        if not (a[0]["feasible"] and b[0]["feasible"]):
            return -math.inf
        return abs(a[0]["objective"] - b[0]["objective"])
    best = max(pairs, key=spread)
    good, poor = sorted(best, key=lambda t: t[0]["objective"])
    return good, poor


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
                     backend=bench["backend"], desc="benchmark_synthetic")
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

    figures.boxplots(rows, methods, rep_dir / "boxplots")
    k = int(bench["figure_instance"]) % len(instances)
    from .routes import read_route
    shown = {r["method"]: read_route(r["route_file"]) for r in rows if r["instance"] == k and r["route_file"]}
    figures.routes_figure(instances[k], shown, rep_dir / "routes_instance")
    if "direct_ipopt" in methods:
        good, poor = _direct_panels(instances[k], planner, int(bench.get("direct_candidates", 4)),
                                    int(bench["seed"]))
        figures.two_panel_figure(
            instances[k],
            [(good[0], _control_polyline(good[1]), "Direct spline: good initial guess"),
             (poor[0], _control_polyline(poor[1]), "Nearby guess: poor local minimum")],
            rep_dir / "direct_spline_local_minima")
        result["direct_spline_figure"] = {"good_objective": good[0]["objective"],
                                          "poor_objective": poor[0]["objective"]}
    write_json(_path(bench["metrics"]), result)
    return result


def _control_polyline(ctrl: np.ndarray) -> np.ndarray:
    return np.asarray(ctrl)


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
}


def run_stage(name: str, params: dict):
    """Run stage ``name`` with ``params``."""
    if name not in STAGES:
        raise StageError(f"unknown stage {name!r}; choose one of {sorted(STAGES)}")
    mod, fn = STAGES[name].split(":")
    return getattr(importlib.import_module(mod), fn)(params)
