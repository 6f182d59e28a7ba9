"""The random-layout stage end to end on two tuning-split instances: paired statistics,
anytime profiles and the targets reach the tables, the figure and the metrics."""
import json

import numpy as np
import pytest

from pipeline.stages.benchmark_random import run_benchmark_random
from pipeline.stages.params import params_from_dict

FAST = {"cmaes": {"max_iter": 15, "n_dense": 100}, "cmaes_warm": {"max_evals": 200, "n_dense": 100},
        "direct_ipopt": {"max_iter": 20, "n_obs": 60, "n_length": 150},
        "direct_ipopt_warm": {"max_iter": 20, "n_obs": 60, "n_length": 150}}
METHODS = ["hierarchical", "graph", "direct_ipopt", "cmaes", "direct_ipopt_warm", "cmaes_warm"]


@pytest.mark.slow
def test_random_stage_statistics_anytime_and_targets(tmp_path):
    params = params_from_dict({"benchmark_random": {
        "split": "tuning", "kinds": {"cluttered": 1, "sparse": 0, "open": 1}, "instances_per_layout": 1,
        "methods": METHODS, "optional_methods": [], "overrides": FAST,
        "out_dir": str(tmp_path / "out"), "report_dir": str(tmp_path / "rep"),
        "metrics": str(tmp_path / "m.json")}, "statistics": {"n_boot": 200}})
    result = run_benchmark_random(params)
    metrics = json.loads((tmp_path / "m.json").read_text())
    assert metrics["split"] == "tuning" and metrics["n_instances"] == 2
    for stem in ("summary", "summary_stats", "comparisons", "anytime", "unused_budget",
                 "open/comparisons", "cluttered/summary_stats"):
        for ext in ("csv", "md", "tex"):
            assert (tmp_path / "rep" / f"{stem}.{ext}").stat().st_size > 0, stem
    for ext in ("pdf", "png"):
        assert (tmp_path / "rep" / f"anytime_profiles.{ext}").stat().st_size > 1000
    comp = {(c["method"], c["baseline"]): c for c in result["comparisons"]}
    assert set(comp) == {("hierarchical", b) for b in METHODS[1:]}
    for c in comp.values():
        assert c["n"] == 2 and c["wins"] + c["ties"] + c["losses"] == 2
        assert 0 <= c["win_rate_ci_low"] <= c["win_rate"] <= c["win_rate_ci_high"] <= 1
    assert result["anytime"] and {a["baseline"] for a in result["anytime"]} == set(METHODS[1:])
    summ = {s["method"]: s for s in result["summary_stats"]}
    assert summ["hierarchical"]["graph_median_s"] >= 0 and summ["hierarchical"]["refinement_median_s"] >= 0
    rt = metrics["reviewer_targets"]
    assert {"best_win_rate_vs_cmaes_warm", "best_win_rate_ci_low_vs_direct_ipopt_warm",
            "cmaes_time_to_reach_best_over_best_runtime", "cmaes_runtime_over_hierarchical",
            "graph_worse_at_best_runtime", "all_hierarchical_routes_verified"} <= set(rt)
    for k, v in rt.items():
        if v.get("never_reached"):         # the median baseline never reached our J: infinite ratio
            assert v["met"] and v["measured"] is None and k.endswith("_time_to_reach_best_over_best_runtime")
            continue
        assert v["met"] == (v["measured"] is not None and np.isfinite(v["measured"]) and (v["measured"] >= float(v["goal"].split()[1])
                            if v["goal"].startswith(">=") else v["measured"] <= float(v["goal"].split()[1])))
    # the Markdown section is rendered from these metrics: every win count it quotes is theirs
    from pipeline.reporting.benchmark_text import render_benchmark_sections

    md = render_benchmark_sections(None, metrics)
    assert "Random layouts" in md and "Split `tuning`: 2 instances" in md
    for c in metrics["comparisons"]:
        if c["method"] == "hierarchical":
            assert f"lower J on {c['wins']} of {c['n']} instances" in md
    for k, v in rt.items():
        assert f"`{k}`" in md and ("**met**" if v["met"] else "**missed**") in md.split(f"`{k}`")[1].split("\n")[0]
