"""Stage ``benchmark_synthetic``: every method on every seeded instance of the fixed
synthetic map; tables, figures and metrics."""
from __future__ import annotations

from ..core.io import write_json
from ..core.paths import project_path as _path
from ..core.routes import read_route
from ..core.scenario import load_scenario, save_scenario
from ..experiments.comparisons import (add_median_intervals, add_ratio_intervals, benchmark_analysis,
                                         median_profiles)
from ..experiments.runner import read_rows, run_pairs, write_rows
from ..experiments.synthetic import direct_panels, synthetic_instance
from ..reporting import figures, tables as report
from ..planning.params import PlannerParams
from .params import BenchmarkSyntheticParams, Params

__all__ = ["run_benchmark_synthetic", "benchmark_params"]


def benchmark_params(params: Params) -> tuple[BenchmarkSyntheticParams, PlannerParams]:
    """(this stage's section, the planner params with its ``overrides`` merged in)."""
    bench = params.benchmark_synthetic
    return bench, params.planner().with_overrides(bench.overrides)


def _print_targets(t: dict) -> None:
    """One line per goal of the benchmark on stderr (the metrics file has them too)."""
    import sys

    lines = [f"lowest median objective: {'yes' if t['lowest_median_objective'] else 'NO'}"]
    lines += [f"speed-up over {m}: {v['measured']:.1f}x (goal {v['required']:g}x: {'met' if v['met'] else 'NOT met'})"
              for m, v in t["speedups"].items()]
    print("benchmark_synthetic goals:\n  " + "\n  ".join(lines), file=sys.stderr)


def run_benchmark_synthetic(params: Params) -> dict:
    """Stage ``benchmark_synthetic``: every method on every instance; tables, figures, metrics."""
    bench, planner = benchmark_params(params)
    base = load_scenario(_path(bench.map))
    out_dir, rep_dir = _path(bench.out_dir), _path(bench.report_dir)
    methods = list(bench.methods)
    instances = [
        synthetic_instance(base, bench.seed + k, n_test_points=bench.n_test_points,
                           n_measurements=bench.n_measurements,
                           min_separation=bench.min_separation)
        for k in range(bench.n_instances)
    ]
    for s in instances:
        save_scenario(s, out_dir / "scenarios" / f"{s.name}.yaml")
    rows = run_pairs(instances, methods, planner, out_dir, n_jobs=bench.n_jobs,
                     backend=bench.backend, scheduler=bench.scheduler, desc="benchmark_synthetic")
    write_rows(out_dir / "results.csv", rows)
    rows = read_rows(out_dir / "results.csv")

    st = params.statistics
    routes = {(r["instance"], r["method"]): read_route(r["route_file"]) if r["route_file"] else None for r in rows}
    analysis = benchmark_analysis(rows, routes, instances, methods, st)
    what = f"Synthetic cluttered map ({len(instances)} instances)"
    report.write_benchmark_tables(analysis, rep_dir, what)
    figures.anytime_figure(median_profiles(analysis["profiles"], {k: "synthetic map" for k in range(len(instances))},
                                           methods), rep_dir / "anytime_profiles")
    paper = report.PAPER_SYNTHETIC
    summary = add_median_intervals(report.summarise(rows, methods, paper), rows, st)
    report.write_table(summary, rep_dir / "summary",
                       caption=f"Synthetic cluttered map, {len(instances)} instances: objective over "
                               f"verified routes, runtime over all runs; paper medians beside ours.")
    result = {"n_instances": len(instances), "methods": {r["method"]: r for r in summary},
              "statistics": {"n_boot": st.n_boot, "level": st.level, "seed": st.seed},
              "summary_stats": analysis["summary"], "comparisons": analysis["comparisons"],
              "anytime": analysis["anytime"], "best_variant": analysis["best_variant"], "roles": analysis["roles"]}
    if "hierarchical" in methods and len(methods) > 1:
        rat = add_ratio_intervals(report.ratios(summary, "hierarchical", paper), rows, "hierarchical", st)
        report.write_table(rat, rep_dir / "ratios",
                           caption="Hierarchical / baseline: ratio of medians (objective over instances both "
                                   "verified, runtime speed-up over all) with paired-bootstrap 95% intervals.")
        result["ratios"] = {r["baseline"]: r for r in rat}
        wins = [{"baseline": c["baseline"], **{k: c[k] for k in ("wins", "ties", "losses", "win_rate",
                                                                "win_rate_ci_low", "win_rate_ci_high",
                                                                "wilcoxon_p", "n")}}
                for c in analysis["comparisons"] if c["method"] == "hierarchical"]
        result["wins"] = {w["baseline"]: w for w in wins}
        report.write_table(wins, rep_dir / "wins", caption="Per-instance wins of hierarchical, win rate with "
                                                           "its bootstrap 95% interval, Wilcoxon signed-rank p.")
        targets = {m: float(x) for m, x in (bench.speedup_targets or {}).items()}
        result["targets"] = report.check_targets(summary, rat, targets)
        _print_targets(result["targets"])

    figures.boxplots(rows, methods, rep_dir / "boxplots")
    k = bench.figure_instance % len(instances)
    shown = {r["method"]: read_route(r["route_file"]) for r in rows if r["instance"] == k and r["route_file"]}
    figures.routes_figure(instances[k], shown, rep_dir / "routes_instance")
    if "direct_ipopt" in methods:
        good, poor = direct_panels(instances[k], planner, bench.direct_candidates,
                                    bench.seed)
        figures.two_panel_figure(
            instances[k],
            [(good[0], good[1], "Direct spline: good initial guess"),
             (poor[0], poor[1], "Nearby initial guess: poor local minimum")],
            rep_dir / "direct_spline_local_minima")
        result["direct_spline_figure"] = {"good_objective": good[0]["objective"],
                                          "poor_objective": poor[0]["objective"]}
    write_json(_path(bench.metrics), result)
    return result
