"""arctic_plan at several budgets, arctic_sweep and report on a tiny georeferenced project."""
import json
import math

import pytest

from pipeline.stages.arctic_plan import run_arctic_plan
from pipeline.stages.errors import StageError
from pipeline.stages.report import run_report


def test_plan_metrics_keyed_by_budget_and_method(tiny_outputs):
    root, params, res = tiny_outputs
    m = json.loads((root / "metrics" / "arctic_plan.json").read_text())
    assert sorted(m["budgets"]) == ["6.5", "9"] and "2" in m["skipped_budgets"]
    assert "shorter than the shortest" in m["skipped_budgets"]["2"]
    for b in ("6.5", "9"):
        for meth in ("hierarchical", "graph"):
            r = m["budgets"][b][meth]
            assert r["feasible"] and r["budget"] == float(b)
            for k in ("rmse_test_points", "weighted_rmse", "posterior_trace", "length_km", "runtime_s"):
                assert math.isfinite(r[k]) and r[k] >= 0, (b, meth, k, r[k])    # no NaN, no inf
            assert r["posterior_trace"] == pytest.approx(r["objective"])
    assert m["resources"]["wall_s"] > 0 and m["resources"]["peak_rss_mb"] > 0
    routes = root / "data" / "processed" / "arctic" / "routes" / "routes"
    assert (routes / "tiny_arctic_B9__hierarchical.json").is_file()
    cruise = root / "reports" / "arctic" / "cruise_plans"
    for ext in ("geojson", "gpx", "csv"):
        assert (cruise / f"tiny_arctic_B6.5__graph.{ext}").is_file()
    for k in ("importance", "truth", "error_maps", "decomposition", "roadmap", "plan_B9_hierarchical"):
        assert any(p.endswith(".png") for p in m["figures"][k]), k
    md = (root / "reports" / "arctic" / "estimation.md").read_text()
    assert "RMSE at test points" in md and "paper: weighted RMSE" in md and "0.521" in md
    assert "\\toprule" in (root / "reports" / "arctic" / "estimation.tex").read_text()


def test_budget_override_and_all_too_short(tiny_outputs, tmp_path):
    from tests.conftest import make_tiny_arctic, tiny_params

    make_tiny_arctic(tmp_path)
    p = tiny_params(tmp_path, budgets=[1.0, 2.0], methods=["graph"])
    with pytest.raises(StageError, match="no budget .* can be planned"):
        run_arctic_plan(p)


def test_sweep_outputs(tiny_outputs):
    root, _, _ = tiny_outputs
    rows = (root / "reports" / "arctic_sweep" / "sweep.csv").read_text().splitlines()
    assert rows[0].startswith("budget,budget_km,method,weighted_rmse") and len(rows) == 1 + 3
    assert (root / "reports" / "arctic_sweep" / "sweep.png").is_file()
    wide = (root / "reports" / "arctic_sweep" / "sweep_plot.csv").read_text().splitlines()
    assert wide[0] == "budget_km,graph_weighted_rmse,graph_J" and len(wide) == 4


def test_report_markdown_and_html(tiny_outputs):
    root, params, _ = tiny_outputs
    out = run_report(params)
    md = (root / "reports" / "report.md").read_text()
    html = (root / "reports" / "report.html").read_text()
    assert "RMSE at test points" in md and "TINY_TEST_FIELD" in md and "Budget sweep" in md
    assert "figures/truth.png" in md and "tiny_arctic_B9__hierarchical.gpx" in md
    assert html.count("data:image/png;base64,") == out["n_figures"] >= 6
    assert "missing figure" not in html and "<table>" in html
