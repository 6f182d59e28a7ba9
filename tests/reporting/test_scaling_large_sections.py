"""The "Scaling" and "The large Arctic case" sections of the report and of ``docs/results.md``,
built from small metrics dicts: present in both pages after the benchmarks, every number from the
metrics (NaN / None as "--"), unmeasured targets as "not measured", graph-only routes said so."""
from __future__ import annotations

import pytest

from pipeline.reporting.cruise_report import large_arctic_blocks, report_blocks, results_blocks, scaling_blocks
from pipeline.reporting.report import render_html, render_markdown
from tests.reporting.test_results_numbers import untraceable

SCALING = {
    "preset": "default", "sizes": {"vertices": [11, 20], "test_points": [35, 150]}, "seeds": [0], "n_plans": 3,
    "fits": {
        "vertices": {"plan_cpu_s": {"exponent": 1.7473, "ci95": [-1.0694, 4.5641], "n": 3, "n_sizes": 3},
                     "plan_wall_s": {"exponent": None, "ci95": None, "n": 1, "n_sizes": 1},
                     "plan_rss_mb": {"exponent": 9.876, "ci95": [8.5, 11.25], "n": 3, "n_sizes": 3}},
        "test_points": {"graph_cpu_s": {"exponent": float("nan"), "ci95": [float("nan"), 2.0], "n": 2,
                                        "n_sizes": 2}}},
    "targets": [{"target": "vertices >= 150: every segment refined", "value": "not measured (preset=full)",
                 "met": None},
                {"target": "exponent in test_points <= 1.2", "value": "0.75 (95% CI -0.21..1.70, n=3)", "met": True},
                {"target": "exponent in obstacles <= 1.1", "value": "1.31 (95% CI 1.2..1.4, n=3)", "met": False}],
    "plans_cpu_s": 117.897, "wall_time_s": 79.73, "load_average_1min": 2.7,
}

LARGE = {
    "enabled": True, "methods_planned": ["hierarchical", "hierarchical_coupled"], "n_pieces": 355,
    "n_land_polygons": 40, "n_vertices": 112, "n_edges": 209, "n_test_points": 200, "n_measurements_at_budget": 128,
    "measurement_spacing": 0.25, "budget_km": 3188.07, "objective_graph": 6.479634,
    "methods": {
        "hierarchical": {"plan_wall_s": 4.93, "plan_cpu_s": 4.87, "peak_rss_mb": 358.2, "objective": 6.479634,
                         "objective_graph": 6.479634, "vs_graph": 0.0, "refined": "5/20", "status": "graph_fallback",
                         "verified": True},
        "hierarchical_coupled": {"plan_wall_s": 25.71, "plan_cpu_s": 25.33, "peak_rss_mb": 480.4,
                                 "objective": 6.392014, "objective_graph": 6.479634, "vs_graph": -0.013522,
                                 "refined": "18/20", "status": "coupled_18_of_20", "verified": False}},
    "targets": {"roadmap_vertices": {"goal": ">= 100", "measured": 112, "met": True},
                "verified_against_true_land": {"goal": "every method: feasible, land check ok", "measured": False,
                                               "met": False},
                "plan_time_s": {"goal": "<= 120 (wall, slowest method)", "measured": 25.7, "met": True}},
}

DISABLED = {"enabled": False, "message": "the large Arctic case is off; enable it with: dvc exp run -S "
                                         "arctic_large.enabled=true"}


def _md(blocks) -> str:
    return render_markdown(blocks, ".")


def _table(blocks, caption_start: str) -> list[dict]:
    return next(b[1] for b in blocks if b[0] == "table" and b[2].startswith(caption_start))


def test_scaling_section_numbers_and_verdicts():
    blocks = scaling_blocks(SCALING)
    assert blocks[0] == ("h2", "Scaling")
    text = _md(blocks)
    para = blocks[1][1]
    for s in ("preset `default`", "vertices 11, 20", "test points 35, 150", "seed 0", "3 plans", "118 CPU s",
              "80 s of wall time", "3x slower", "one seed", "interval is wide"):
        assert s in para, s
    fits = _table(blocks, "Fitted exponents")
    # wall and CPU times only: no memory row
    assert [(r["axis"], r["quantity"]) for r in fits] == [("vertices", "plan CPU time"), ("vertices", "plan wall time"),
                                                          ("test points", "graph CPU time")]
    assert fits[0] == {"axis": "vertices", "quantity": "plan CPU time", "exponent": "1.75",
                       "95% interval": "[-1.07, 4.56]", "n points": "3", "sizes": "3"}
    # None and NaN exponents / intervals render as "--"
    assert fits[1]["exponent"] == "--" and fits[1]["95% interval"] == "--" and fits[1]["n points"] == "1"
    assert fits[2]["exponent"] == "--" and fits[2]["95% interval"] == "--"
    assert "9.88" not in text and "nan" not in text.lower() and "None" not in text
    targets = _table(blocks, "Targets of benchmark_scaling")
    assert [r["verdict"] for r in targets] == ["not measured", "met", "missed"]
    assert targets[1]["value"] == "0.75 (95% CI -0.21..1.70, n=3)"
    assert untraceable(text, sorted({117.897, 79.73, 1.7473, 1.0694, 4.5641, 3.0, 1.0, 0.0, 11.0, 20.0, 35.0,
                                     150.0, 0.75, 0.21, 1.7, 1.31, 1.2, 1.4, 1.1})) == []


def test_scaling_figures_only_where_given():
    assert not any(b[0] == "figure" for b in scaling_blocks(SCALING))
    figs = [b for b in scaling_blocks(SCALING, {"scaling_cpu": "reports/scaling/scaling_cpu.png"}) if b[0] == "figure"]
    assert [b[1] for b in figs] == ["reports/scaling/scaling_cpu.png"]
    assert scaling_blocks(None) == [] and large_arctic_blocks(None) == []


def test_large_case_enabled():
    blocks = large_arctic_blocks(LARGE)
    assert blocks[0] == ("h2", "The large Arctic case")
    para = blocks[1][1]
    for s in ("355 convex land pieces", "112 vertices", "209 edges", "200 test points", "128 measurements",
              "3188 km"):
        assert s in para, s
    rows = _table(blocks, "The large Arctic case per method")
    assert len(rows) == 2
    h, c = rows
    assert (h["J"], h["J vs graph-only"], h["segments refined"], h["status"], h["verified"]) == \
        ("6.4796", "+0.0%", "5/20", "graph_fallback", "yes")
    assert (c["J"], c["J vs graph-only"], c["segments refined"], c["verified"]) == ("6.3920", "-1.4%", "18/20", "no")
    assert (c["plan wall (s)"], c["CPU (s)"], c["peak (MiB)"]) == ("25.7", "25.3", "480")
    notes = next(b[1] for b in blocks if b[0] == "ul")
    assert "graph-only route" in notes[0] and "graph_fallback" in notes[0]
    assert "graph-only route" not in notes[1] and "-1.4%" in notes[1]
    targets = _table(blocks, "Targets of the large Arctic case")
    assert [(r["target"], r["measured"], r["verdict"]) for r in targets] == [
        ("roadmap vertices", 112, "met"), ("verified against true land", "no", "missed"),
        ("plan time s", "25.7", "met")]
    # the percentage is vs_graph times 100; every other number is a metrics value
    vals = sorted({355.0, 112.0, 209.0, 200.0, 128.0, 3188.07, 6.479634, 6.392014, 0.013522, 0.0, 5.0, 20.0,
                   18.0, 4.93, 4.87, 358.2, 25.71, 25.33, 480.4, 100.0, 25.7, 120.0, 10.0})
    assert untraceable(_md(blocks), vals) == []
    # the percentage (-1.4%) is vs_graph times 100, which the numbers check accepts; a typed one is not
    assert untraceable("-1.5%", vals) == ["line 1: -1.5"]


def test_large_case_fallback_by_status_alone_and_missing_numbers():
    m = {**LARGE, "budget_km": None, "methods": {"hierarchical": {
        **LARGE["methods"]["hierarchical"], "vs_graph": None, "status": "graph_fallback_no_refinement",
        "plan_wall_s": float("nan"), "peak_rss_mb": None}}}
    blocks = large_arctic_blocks(m)
    (row,) = _table(blocks, "The large Arctic case per method")
    assert row["J vs graph-only"] == "--" and row["plan wall (s)"] == "--" and row["peak (MiB)"] == "--"
    assert "budget of -- km" in blocks[1][1]
    notes = next(b[1] for b in blocks if b[0] == "ul")
    assert len(notes) == 1 and "returned the graph-only route" in notes[0]
    assert "nan" not in _md(blocks).lower()


def test_large_case_disabled():
    blocks = large_arctic_blocks(DISABLED)
    assert blocks == [("h2", "The large Arctic case"), ("p", f"Not run: {DISABLED['message']}.")]


def _inputs(**extra) -> dict:
    case = {"label": "tiny", "kind": "observations", "n_cruises": 2, "budget_unit_km": 100.0, "budgets": ["9"],
            "high_budget": "9", "low_budget": "9", "settings": {}, "kernel": {"lengthscale": 0.7, "variance": 0.05,
                                                                              "noise_variance": 1e-3},
            "prior_mean": 0.5, "n_water_cells": 10, "prior_weighted_rmse": 0.1}
    return {"cases": {"tiny": case}, "benchmarks": {"synthetic map": {"targets": {}}}, **extra}


@pytest.mark.parametrize("build", [report_blocks, results_blocks])
def test_both_pages_have_the_sections_after_the_benchmarks(build, monkeypatch):
    import pipeline.reporting.cruise_report as cr

    monkeypatch.setattr(cr, "_arctic_blocks", lambda inputs, with_figures: [])
    blocks = build(_inputs(scaling=SCALING, arctic_large=LARGE))
    heads = [b[1] for b in blocks if b[0] == "h2"]
    i = heads.index("Benchmark: synthetic map")
    assert heads[i + 1: i + 3] == ["Scaling", "The large Arctic case"]
    md = _md(blocks)
    assert "| vertices | plan CPU time | 1.75 | [-1.07, 4.56] | 3 | 3 |" in md
    assert "6.3920" in md and "-1.4%" in md
    html = render_html(blocks, "t")
    assert "<h2>Scaling</h2>" in html and "<h2>The large Arctic case</h2>" in html
    # disabled: the message, no table
    blocks = build(_inputs(scaling=SCALING, arctic_large=DISABLED))
    md = _md(blocks)
    assert "Not run: the large Arctic case is off" in md and "per method" not in md
    # no metrics: no sections
    heads = [b[1] for b in build(_inputs()) if b[0] == "h2"]
    assert "Scaling" not in heads and "The large Arctic case" not in heads


def test_report_figures_from_inputs(monkeypatch):
    import pipeline.reporting.cruise_report as cr

    monkeypatch.setattr(cr, "_arctic_blocks", lambda inputs, with_figures: [])
    figs = {"scaling_cpu": "reports/scaling/scaling_cpu.png", "scaling_rss": "reports/scaling/scaling_rss.png"}
    rep = [b for b in report_blocks(_inputs(scaling=SCALING, figures=figs)) if b[0] == "figure"]
    assert [b[1] for b in rep] == list(figs.values())
    assert not any(b[0] == "figure" for b in results_blocks(_inputs(scaling=SCALING, figures=figs)))


@pytest.mark.parametrize("build", [report_blocks, results_blocks])
def test_full_sizes_run_is_its_own_section_with_its_note(build, monkeypatch):
    """The full-sizes run (made by hand) follows the default run's section, headed by the note
    that says how it was made; without its metrics it is left out."""
    import pipeline.reporting.cruise_report as cr

    monkeypatch.setattr(cr, "_arctic_blocks", lambda inputs, with_figures: [])
    full = {**SCALING, "preset": "full"}
    blocks = build(_inputs(scaling=SCALING, scaling_full=full))
    heads = [b[1] for b in blocks if b[0] == "h2"]
    i = heads.index("Scaling")
    assert heads[i + 1] == cr.FULL_SCALING_TITLE
    j = [k for k, b in enumerate(blocks) if b == ("h2", cr.FULL_SCALING_TITLE)][0]
    assert blocks[j + 1] == ("p", cr.FULL_SCALING_NOTE) and "benchmarks/scaling_full.yaml" in cr.FULL_SCALING_NOTE
    assert "preset `full`" in blocks[j + 2][1]
    assert cr.FULL_SCALING_TITLE not in [b[1] for b in build(_inputs(scaling=SCALING)) if b[0] == "h2"]


def test_the_long_split_note_names_its_layout_seeds():
    from pipeline.reporting.cruise_report import _long_split_note, _seed_runs

    assert _seed_runs([13002, 13000, 13001, 13100, 13200, 13201]) == "13000-13002, 13100, 13200-13201"
    note = _long_split_note({"n_instances": 60, "n_layouts": 3, "layout_seeds": [13000, 13100, 13101],
                             "wall_time_s": 901.4})
    assert "60 instances on 3 layouts (layout seeds 13000, 13100-13101)" in note and "901 s" in note
    # metrics written before the seeds were recorded still render
    assert "the test seed range" in _long_split_note({"n_instances": 60, "n_layouts": 12})
