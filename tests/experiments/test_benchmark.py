"""The synthetic benchmark: instances, the small preset end to end, tables."""
import csv
import json

from pipeline.core.io import strict_json

import numpy as np
import pytest

from pipeline.experiments.synthetic import synthetic_instance
from pipeline.stages.params import BenchmarkSyntheticParams, params_from_dict
from pipeline.core.evaluation import verify_route
from pipeline.reporting.tables import check_targets, format_table, ratios, summarise
from pipeline.core.routes import read_route
from pipeline.core.scenario import load_scenario, points_in_free_space, scenario_from_dict, scenario_to_dict
from pipeline.stages.benchmark_synthetic import run_benchmark_synthetic

from pathlib import Path

SYN = Path(__file__).resolve().parents[2] / "data" / "scenarios" / "synthetic_cluttered.yaml"


def test_synthetic_map_is_as_specified():
    s = load_scenario(SYN)
    assert (s.domain.xmax - s.domain.xmin, s.domain.ymax - s.domain.ymin) == (3.5, 3.5)
    assert len(s.obstacles) == 12
    kinds = {type(o).__name__ for o in s.obstacles}
    assert kinds == {"Polygon", "Circle"}
    assert s.graph.vertices.shape == (11, 2) and s.graph.edges.shape == (22, 2)
    k = s.kernel
    assert (k.lengthscale, k.variance, k.noise_variance, s.budget) == (0.35, 10.0, 0.1, 14.0)
    assert s.test_points.shape == (35, 2)


def test_instances_are_seeded_and_valid():
    base = load_scenario(SYN)
    bench = BenchmarkSyntheticParams()
    a, b, c = (synthetic_instance(base, s, n_test_points=bench.n_test_points, min_separation=bench.min_separation)
               for s in (3, 3, 4))
    assert np.array_equal(a.test_points, b.test_points) and np.array_equal(a.start, b.start)
    assert not np.array_equal(a.test_points, c.test_points)
    for s in (a, c):
        assert np.linalg.norm(s.start - s.goal) >= 1.0
        assert any(np.array_equal(s.start, v) for v in base.graph.vertices)
        assert points_in_free_space(s, s.test_points).all()
        scenario_from_dict(scenario_to_dict(s))       # round-trips through validation


def test_tables_render():
    rows = [
        {"method": "hierarchical", "instance": 0, "objective": 1.0, "runtime_s": 0.5, "feasible": True},
        {"method": "graph", "instance": 0, "objective": 2.0, "runtime_s": 0.1, "feasible": True},
        {"method": "graph", "instance": 1, "objective": 9.0, "runtime_s": 0.1, "feasible": False},
    ]
    summ = summarise(rows, ["hierarchical", "graph"])
    assert summ[1]["feasible"] == 1 and summ[1]["objective_median"] == 2.0   # infeasible excluded
    rat = ratios(summ)
    assert rat[0]["objective_ratio"] == 0.5 and rat[0]["runtime_ratio"] == 5.0
    assert rat[0]["speedup"] == pytest.approx(0.2)
    # graph is 5x faster than hierarchical here: a 0.1x goal is met, a 1x goal is not
    assert check_targets(summ, rat, {"graph": 0.1})["all_met"]
    missed = check_targets(summ, rat, {"graph": 1.0})
    assert missed["lowest_median_objective"] and not missed["speedups"]["graph"]["met"]
    assert not missed["all_met"]
    worse = summarise(rows[:1] + [{**rows[1], "objective": 0.5}], ["hierarchical", "graph"])
    assert not check_targets(worse, ratios(worse), {})["lowest_median_objective"]
    md, tex = format_table(summ, "md"), format_table(summ, "tex", "cap_tion")
    assert md.count("\n") == 4 and r"\begin{tabular}" in tex and r"cap\_tion" in tex
    assert list(csv.DictReader(format_table(summ, "csv").splitlines()))[0]["method"] == "hierarchical"


@pytest.mark.slow
def test_small_preset_outputs_complete_and_consistent(tmp_path):
    params = params_from_dict({
        "benchmark_synthetic": {
            "n_instances": 2, "n_jobs": 2,
            "out_dir": str(tmp_path / "out"), "report_dir": str(tmp_path / "rep"),
            "metrics": str(tmp_path / "metrics.json"),
            "overrides": {"cmaes": {"max_iter": 20}, "direct_ipopt": {"max_iter": 30}},
            "direct_candidates": 1, "methods": ["hierarchical", "graph", "direct_ipopt", "cmaes"],
        },
    })
    result = run_benchmark_synthetic(params)
    methods = ["hierarchical", "graph", "direct_ipopt", "cmaes"]
    with open(tmp_path / "out" / "results.csv") as f:
        rows = list(csv.DictReader(f))
    assert sorted((int(r["instance"]), r["method"]) for r in rows) == sorted(
        (k, m) for k in range(2) for m in methods)
    for r in rows:
        assert r["route_file"], r["status"]
        route = read_route(r["route_file"])
        scen = load_scenario(tmp_path / "out" / "scenarios" / f"{route['scenario']}.yaml")
        rep = verify_route(scen, route)
        assert rep["ok"] == (r["feasible"] == "True") == route["feasible"]
        assert float(r["objective"]) == pytest.approx(route["objective"], rel=1e-12)
    for stem in ("summary", "ratios", "wins", "summary_stats", "comparisons", "anytime"):
        for ext in ("csv", "md", "tex"):
            assert (tmp_path / "rep" / f"{stem}.{ext}").stat().st_size > 0
    for stem in ("boxplots", "routes_instance", "direct_spline_local_minima", "anytime_profiles"):
        for ext in ("pdf", "png"):
            assert (tmp_path / "rep" / f"{stem}.{ext}").stat().st_size > 1000
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics == strict_json(json.loads(json.dumps(result))) and set(metrics["methods"]) == set(methods)
    for w in metrics["wins"].values():           # every win count comes with its interval
        assert 0 <= w["win_rate_ci_low"] <= w["win_rate"] <= w["win_rate_ci_high"] <= 1
    for r in metrics["ratios"].values():
        assert r["speedup_ci_low"] <= r["speedup"] <= r["speedup_ci_high"]
    # the goals, recomputed here from the raw rows and the stage's params (not from the summary)
    goals = metrics["targets"]
    required = {"direct_ipopt": 10.0, "cmaes": 20.0}          # benchmark_synthetic.speedup_targets
    runtime = {m: np.median([float(r["runtime_s"]) for r in rows if r["method"] == m]) for m in methods}
    assert set(goals["speedups"]) == set(required)
    met = {}
    for m, req in required.items():
        measured = runtime[m] / runtime["hierarchical"]
        met[m] = measured >= req
        assert goals["speedups"][m] == {"required": req, "measured": pytest.approx(measured, rel=1e-12), "met": met[m]}
    med = {m: np.median([float(r["objective"]) for r in rows if r["method"] == m and r["feasible"] == "True"])
           for m in methods if any(r["method"] == m and r["feasible"] == "True" for r in rows)}
    lowest = all(med["hierarchical"] < v for m, v in med.items() if m != "hierarchical")
    assert goals["lowest_median_objective"] == lowest
    assert goals["all_met"] == (lowest and all(met.values()))
