"""arctic_plan@CASE at several budgets and settings, arctic_summary, arctic_sweep and report on a tiny
georeferenced project."""
import json
import math

import numpy as np
import pytest

from pipeline.stages.arctic_plan import run_arctic_plan
from pipeline.stages.errors import StageError
from pipeline.stages.report import run_report


def test_plan_metrics_keyed_by_setting_budget_and_method(tiny_outputs):
    root, params, res = tiny_outputs
    m = json.loads((root / "metrics" / "arctic" / "plans" / "tiny.json").read_text())
    assert set(m["settings"]) == {"paper", "underway"} and m["n_cruises"] == 5
    for st in ("paper", "underway"):
        s = m["settings"][st]
        assert sorted(s["plans"]) == ["6.5", "9"]
        assert "2" in m["skipped_budgets"][st] and "shorter than the shortest" in m["skipped_budgets"][st]["2"]
        for b in ("6.5", "9"):
            for meth in ("hierarchical", "graph"):
                r = s["plans"][b][meth]
                assert r["feasible"] and r["budget"] == float(b)
                c = r["cruises"]
                for k in ("weighted_rmse", "weighted_rmse_ci_low", "weighted_rmse_ci_high", "rmse_test_points",
                          "expected_weighted_rmse", "prior_weighted_rmse"):
                    assert math.isfinite(c[k]) and c[k] >= 0, (st, b, meth, k)
                assert c["weighted_rmse_ci_low"] <= c["weighted_rmse"] <= c["weighted_rmse_ci_high"]
                assert c["n_cruises"] == 5
                assert 0 <= r["error_split"]["far_error_share"] <= 1
            vs = s["plans"][b]["hierarchical"]["vs_graph"]
            assert vs["n_cruises"] == 5 and vs["ci_low"] <= vs["mean_difference"] <= vs["ci_high"]
            assert "vs_graph" not in s["plans"][b]["graph"]
            bound = s["bound"][b]
            assert 0 <= bound["untouchable_share"] <= 1 and 0 < bound["max_weight_share_seen"] <= 1
        assert "hierarchical" in s["high_vs_low"]
    # underway sampling: the count follows the length; fixed count: always 12
    und = m["settings"]["underway"]["plans"]["9"]["graph"]
    assert und["cruises"]["n_measurements"] == int(np.floor(und["length_km"] / 50 + 1e-9)) + 1
    assert m["settings"]["paper"]["plans"]["9"]["graph"]["cruises"]["n_measurements"] == 12
    routes = root / "data" / "processed" / "arctic" / "plans" / "tiny" / "routes"
    assert (routes / "tiny_arctic_tiny_paper_B9__hierarchical.json").is_file()
    cruise = root / "reports" / "arctic" / "tiny" / "cruise_plans"
    for ext in ("geojson", "gpx", "csv"):
        assert (cruise / f"tiny_arctic_tiny_underway_B6.5__graph.{ext}").is_file()
    for k in ("truth", "error_maps_paper", "plan_paper_B9_graph"):
        assert any(p.endswith(".png") for p in m["figures"][k]), k
    md = (root / "reports" / "arctic" / "tiny" / "estimation.md").read_text()
    assert "weighted RMSE, mean [95% CI]" in md and "paper: weighted RMSE" in md and "0.521" in md
    assert "\\toprule" in (root / "reports" / "arctic" / "tiny" / "estimation.tex").read_text()
    assert (root / "reports" / "arctic" / "tiny" / "where_the_error_is.csv").is_file()


def test_paper_values_only_on_the_paper_method(tiny_outputs):
    root, _, _ = tiny_outputs
    rows = (root / "reports" / "arctic" / "tiny" / "estimation.csv").read_text().splitlines()[1:]
    with_paper = [r for r in rows if "0.521" in r or "0.381" in r]
    assert with_paper and all(r.startswith("paper,") and "Hierarchical (ours)" in r for r in with_paper)


def test_summary_and_targets(tiny_outputs):
    root, _, _ = tiny_outputs
    s = json.loads((root / "metrics" / "arctic" / "summary.json").read_text())
    assert {r["setting"] for r in s["rows"]} == {"paper", "underway"}
    t = s["targets"]
    assert t["target_case"] == "tiny" and isinstance(t["below_graph_by_goal"]["met"], bool)
    assert "tiny" in t["every_case_below_graph"]
    assert (root / "reports" / "arctic" / "summary" / "summary.png").is_file()
    # the best row carries what limits it: the GP's expected change and stations with no route
    best = t["below_graph_by_goal"]["best_row"]
    assert best["relative_vs_graph"] == t["below_graph_by_goal"]["best_measured"]
    plans = json.loads((root / "metrics" / "arctic" / "plans" / "tiny.json").read_text())
    sres = plans["settings"][best["setting"]]
    exp = {m: sres["plans"][best["budget"]][m]["cruises"]["expected_weighted_rmse"] for m in (best["best"], "graph")}
    assert best["expected_vs_graph"] == pytest.approx(exp[best["best"]] / exp["graph"] - 1)


def test_the_high_low_target_names_each_setting_and_a_planner_that_got_better_on_a_worse_map(tiny_outputs):
    from pipeline.reporting.cruise_report import _high_low_detail

    root, _, _ = tiny_outputs
    hl = json.loads((root / "metrics" / "arctic" / "summary.json").read_text())["targets"]["high_below_low"]
    assert {r["setting"] for r in hl["settings"]} == {"paper", "underway"}
    assert [r["relative"] for r in hl["settings"]] == hl["measured"]
    assert hl["met"] == any(r["below"] for r in hl["settings"])
    rows = [{"setting": "paper", "relative": 0.048, "ci": [0.045, 0.052], "below": False,
             "objective_high": 0.0382, "objective_low": 0.0405},
            {"setting": "underway", "relative": -0.069, "ci": [-0.075, -0.063], "below": True,
             "objective_high": 0.2327, "objective_low": 0.2403}]
    text = _high_low_detail({"settings": rows})
    assert "paper: +4.8% [+4.5, +5.2]" in text and "underway: -6.9% [-7.5, -6.3]" in text
    assert "J fell from 0.0405 to 0.0382" in text and "underway setting" not in text
    # a high budget that is worse for the planner's J too gets no such sentence
    rows[0]["objective_high"] = 0.05
    assert "J fell" not in _high_low_detail({"settings": rows})


def test_a_missed_arctic_target_says_why_with_its_numbers():
    from pipeline.reporting.cruise_report import _headroom_sentence

    row = {"setting": "underway", "budget_km": 6500.0, "expected_vs_graph": -0.111, "greedy_vs_graph": -0.346}
    text = _headroom_sentence({"met": False, "goal": -0.15, "best_row": row})
    assert "-11.1%" in text and "-34.6%" in text and "6500 km" in text and "would miss the goal" in text
    # an expected change beyond the goal does not claim the model rules the goal out
    assert "would miss" not in _headroom_sentence({"met": False, "goal": -0.05, "best_row": row})
    assert _headroom_sentence({"met": True, "goal": -0.15, "best_row": row}) == ""


def test_plan_metrics_say_how_each_hierarchical_route_used_its_segments(tiny_outputs):
    root, _, _ = tiny_outputs
    m = json.loads((root / "metrics" / "arctic" / "plans" / "tiny.json").read_text())
    for st in ("paper", "underway"):
        for b in ("6.5", "9"):
            plans = m["settings"][st]["plans"][b]
            seg = plans["hierarchical"]["segments"]
            assert 1 <= seg["n"] and 0 <= seg["curved"] <= seg["n"] and 0 <= seg["no_slack"] <= seg["n"]
            assert 0 < seg["allocated"] <= float(b) + 1e-9            # the allocation hands out at most B
            assert plans["graph"]["segments"] is None


def _segment_route(status, fallbacks, rounds, to_straight=False):
    return {"status": status, "budget": 12.0, "stages": {
        "allocation": {"lengths": [2.0, 3.0, 5.0]},
        "refinement": {"n_segments": 3, "n_refined": 3 - len(fallbacks), "fallbacks": fallbacks},
        "redistribution": [{"accepted": a, "to_straight": to_straight} for a in rounds]}}


def test_segment_counts_read_the_route_held():
    from pipeline.core.routes import segment_counts

    r = segment_counts(_segment_route("refined_1_of_3", {"0": "no_slack", "2": "no_slack"}, [True, False]))
    assert r == {"n": 3, "curved": 1, "no_slack": 2, "allocated": 10.0, "redistribution_rounds": 2,
                 "redistribution_kept": 1, "redistribution_to_straight": False,
                 "planned_budget": 12.0}
    assert segment_counts(_segment_route("refined", {}, [True], to_straight=True))["redistribution_to_straight"]
    assert segment_counts(_segment_route("coupled", {}, []))["curved"] == 3
    assert segment_counts(_segment_route("graph_fallback", {}, []))["curved"] == 0
    assert segment_counts({"status": "optimal", "stages": {"graph": {}}}) is None


def test_a_route_short_of_its_budget_gets_a_sentence_on_why():
    from pipeline.reporting.cruise_report import _budget_use_sentences

    def plan(length_km, seg, method="hierarchical"):
        return {method: {"feasible": True, "length_km": length_km, "budget_km": 6500.0, "segments": seg}}

    short = {"n": 29, "curved": 1, "no_slack": 28, "allocated": 65.0, "redistribution_rounds": 2,
             "redistribution_kept": 1}
    res = {"budget_unit_km": 100.0, "high_budget": "65", "settings": {
        "underway": {"plans": {"65": plan(4532.0, {**short, "redistribution_to_straight": True})}},
        "paper": {"plans": {"65": {**plan(6400.0, short), **plan(5000.0, {**short, "no_slack": 0, "curved": 29},
                                                                   "hierarchical_coupled")}}}}}
    out = _budget_use_sentences(res)
    assert len(out) == 2                                     # the route at 98% of its budget needs none
    und, pap = out
    assert und.startswith("underway, 6500 km") and "4532 km (70% of the budget)" in und
    assert "1 of its 29 segments is curved" in und and "gave 28 of them no budget" in und
    assert "kept 1 of its 2 rounds" in und and "the straight ones too" in und
    assert "coupled" in pap and "29 of its 29 segments are curved" in pap and "handed out 6500 km" in pap
    assert "redistribution" not in pap                       # the coupled sweeps reallocate themselves


def test_all_budgets_too_short_is_an_error(tmp_path):
    from tests.conftest import make_tiny_arctic, tiny_params

    make_tiny_arctic(tmp_path)
    p = tiny_params(tmp_path, budgets=[1.0, 2.0], methods=["graph"])
    with pytest.raises(StageError, match="no budget .* can be planned"):
        run_arctic_plan(p, "tiny")


def test_sweep_outputs(tiny_outputs):
    root, _, _ = tiny_outputs
    rows = (root / "reports" / "arctic_sweep" / "sweep.csv").read_text().splitlines()
    assert rows[0].startswith("budget,budget_km,method,weighted_rmse") and len(rows) == 1 + 3
    assert (root / "reports" / "arctic_sweep" / "sweep.png").is_file()
    wide = (root / "reports" / "arctic_sweep" / "sweep_plot.csv").read_text().splitlines()
    assert wide[0] == "budget_km,graph_weighted_rmse,graph_J" and len(wide) == 4


def test_report_markdown_html_and_results(tiny_outputs):
    root, params, _ = tiny_outputs
    out = run_report(params)
    md = (root / "reports" / "report.md").read_text()
    html = (root / "reports" / "report.html").read_text()
    assert "What the plan buys for the map" in md and "TINY_TEST_FIELD" in md and "Budget sweep" in md
    assert "Where the error is" in md and "Targets" in md
    assert "tiny_arctic_tiny_paper_B9__hierarchical.gpx" in md
    assert html.count("data:image/png;base64,") == out["n_figures"] >= 4
    assert "missing figure" not in html and "<table>" in html
    res = (root / "docs" / "results.md").read_text()
    assert res.startswith("# Results") and "do not edit by hand" in res and "](" not in res   # no images


def test_long_test_split_section_appears_with_its_note(tiny_outputs, tmp_path):
    """The long test split (run by hand) gets its own benchmark section, headed by a note that
    says how it was run and how many instances it has, only when its metrics file exists."""
    from pipeline.core.io import write_json
    from pipeline.reporting.cruise_report import LONG_SPLIT, report_blocks
    from pipeline.stages.report import collect_inputs

    root, params, _ = tiny_outputs
    assert LONG_SPLIT not in collect_inputs(params)["benchmarks"]
    from pathlib import Path

    path = Path(params.report.long_benchmark_metrics)
    assert path.is_absolute() and path.is_relative_to(root)        # the tiny project's, not the repository's
    write_json(path, {"n_instances": 60, "n_layouts": 12, "wall_time_s": 1234.4, "targets": {}})
    try:
        inputs = collect_inputs(params)
        assert LONG_SPLIT in inputs["benchmarks"]
        blocks = report_blocks(inputs)
        note = blocks[blocks.index(("h2", f"Benchmark: {LONG_SPLIT}")) + 1][1]
        assert "60 instances on 12 layouts" in note and "1234 s of wall time" in note
        assert "benchmarks/long_test_split.yaml" in note
        run_report(params)
        md = (root / "reports" / "report.md").read_text()
        assert f"Benchmark: {LONG_SPLIT}" in md and "60 instances on 12 layouts" in md
    finally:
        path.unlink(missing_ok=True)


@pytest.mark.parametrize("share,needle", [(0.0, "rules out less than 0.5%"), (0.2, "at least 20% of the prior map")])
def test_the_reach_bound_is_stated_only_when_it_rules_something_out(tiny_outputs, share, needle):
    import copy

    from pipeline.reporting.cruise_report import _case_sentences

    root, _, _ = tiny_outputs
    res = copy.deepcopy(json.loads((root / "metrics" / "arctic" / "plans" / "tiny.json").read_text()))
    for sres in res["settings"].values():
        sres["bound"][res["high_budget"]]["untouchable_share"] = share
    text = " ".join(_case_sentences(res))
    assert needle in text and ("at least 0%" not in text)
