"""The budget ladder (pipeline.planning.ladder): a loose budget never gives a worse route than
half of it."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from pipeline.core.routes import PlanResult
from pipeline.core.scenario import load_scenario, scenario_from_dict
from pipeline.planning.params import PlannerParams

SYNTHETIC = Path(__file__).resolve().parents[2] / "data" / "scenarios" / "synthetic_cluttered.yaml"


def _corridor(budget: float):
    return scenario_from_dict({
        "name": "corridor", "domain": {"xmin": 0.0, "xmax": 4.0, "ymin": 0.0, "ymax": 2.0}, "obstacles": [],
        "graph": {"vertices": [[0.5, 1.0], [3.5, 1.0]], "edges": [[0, 1]]},
        "kernel": {"lengthscale": 0.3, "variance": 1.0, "noise_variance": 0.1},
        "test_points": [[2.0, 1.4]], "start": [0.5, 1.0], "goal": [3.5, 1.0], "budget": budget,
        "n_measurements": 10})


@pytest.mark.parametrize("ratio,calls,kept_budget", [
    (None, [40.0], 40.0), (5.0, [40.0], 40.0), (2.0, [40.0, 20.0, 10.0], 20.0)])
def test_the_ladder_climbs_down_while_the_ratio_holds_and_keeps_the_lowest_j(monkeypatch, ratio, calls,
                                                                              kept_budget):
    """Rungs B, B/2, B/4 while B >= ratio x the graph path's length (10 here); each rung keeps
    the lower J of its own route and the rung below's, evaluated for its own scenario."""
    import pipeline.planning.refinement as ref
    from pipeline.planning.ladder import with_budget_ladder

    seen = []

    def plan_once(sc, params):
        seen.append(sc.budget)
        return PlanResult(path=np.array([[sc.budget, 0.0], [0.0, 0.0]]), status="x",
                          stages={"graph": {"length": 10.0}, "anytime": [[0.1, 9.0, "graph"]]})

    j_of_budget = {40.0: 5.0, 20.0: 3.0, 10.0: 4.0}
    monkeypatch.setattr(ref, "route_objective", lambda sc, path: j_of_budget[float(path[0, 0])])
    params = PlannerParams().with_overrides({"refinement": {"budget_ladder": ratio}})
    out = with_budget_ladder(plan_once, _corridor(40.0), params)
    assert seen == calls
    assert out.path[0, 0] == kept_budget
    if ratio == 2.0:
        lad = out.stages["ladder"]
        assert lad["kept"] == "half" and lad["objective"] == 5.0 and lad["half_budget_objective"] == 3.0
        assert lad["below"]["kept"] == "full" and lad["below"]["budget"] == 20.0
        assert out.stages["anytime"][-1][1] == 3.0 and out.stages["anytime"][-1][2] == "ladder"
        times = [e[0] for e in out.stages["anytime"]]
        assert times == sorted(times)
        assert all(b[1] <= a[1] for a, b in zip(out.stages["anytime"], out.stages["anytime"][1:]))
    else:
        assert "ladder" not in out.stages


@pytest.mark.parametrize("budget,rungs", [(1e9, 4), (1e9, 1), (40.0, 1), (480.0, 4)])
def test_a_huge_budget_plans_at_most_the_rungs_nearest_the_graph_path(budget, rungs):
    """B = 1e9 took 25 plans (B, B/2, ... down to 3x the graph path's length 10); with
    ``budget_ladder_rungs`` the ladder skips to the last rungs, and below the cap it halves."""
    from pipeline.planning.ladder import with_budget_ladder

    seen = []

    def plan_once(sc, params):
        seen.append(sc.budget)
        return PlanResult(path=np.array([[0.0, 0.0], [1.0, 0.0]]), status="x", stages={"graph": {"length": 10.0}})

    params = PlannerParams().with_overrides({"refinement": {"budget_ladder": 3.0, "budget_ladder_rungs": rungs}})
    out = with_budget_ladder(plan_once, _corridor(budget), params)
    assert out.stages["ladder"]["lower_budget"] == seen[1]
    halvings = [budget / 2.0**i for i in range(64) if i == 0 or budget / 2.0 ** (i - 1) >= 30.0]
    assert seen[0] == budget and seen[1:] == halvings[-min(rungs, len(halvings) - 1):]
    assert len(seen) == 1 + min(rungs, len(halvings) - 1)
    assert 15.0 <= seen[-1] < 30.0


def test_on_the_synthetic_map_budget_60_is_no_worse_than_budget_30():
    """Without the ladder ``hierarchical`` scored J 53.2 at budget 60 and 51.0 at 30 (the
    allocation handed out the whole budget and the longer route thinned its measurements)."""
    from pipeline.planning.registry import plan

    base = load_scenario(SYNTHETIC)
    p = PlannerParams()
    r30 = plan(dataclasses.replace(base, budget=30.0), "hierarchical", p)
    r60 = plan(dataclasses.replace(base, budget=60.0), "hierarchical", p)
    assert r30["feasible"] and r60["feasible"]
    assert r60["objective"] <= r30["objective"] + 1e-9
    assert r60["stages"]["ladder"]["kept"] == "half"
    assert r60["length"] <= 60.0 and r60["budget"] == 60.0


def test_the_report_says_when_the_ladder_kept_a_route_planned_for_less():
    """The route's planned budget follows the ladder's rungs, and the report's budget-use
    sentence names it."""
    from pipeline.core.routes import planned_budget
    from pipeline.reporting.cruise_report import _budget_use_sentences

    lad = {"budget": 60.0, "kept": "half", "below": {"budget": 30.0, "kept": "full"}}
    route = {"budget": 60.0, "stages": {"ladder": lad}}
    assert planned_budget(route) == 30.0
    assert planned_budget({"budget": 60.0, "stages": {}}) == 60.0
    assert planned_budget({"budget": 60.0, "stages": {"ladder": {**lad, "below": {**lad["below"], "kept": "half"}}}}) \
        == 15.0
    skipped = {"budget": 1e9, "kept": "half", "lower_budget": 238.4, "below": {"budget": 238.4, "kept": "full"}}
    assert planned_budget({"budget": 1e9, "stages": {"ladder": skipped}}) == 238.4    # a rung skipped to
    seg = {"n": 3, "curved": 3, "no_slack": 0, "allocated": 28.0, "planned_budget": 30.0}
    res = {"budget_unit_km": 100.0, "high_budget": 60,
           "settings": {"paper": {"plans": {60: {"hierarchical_polish": {
               "segments": seg, "feasible": True, "length_km": 2700.0, "budget_km": 6000.0}}}}}}
    (text,) = _budget_use_sentences(res)
    assert "the budget ladder kept the route planned for 3000 km" in text
    res["settings"]["paper"]["plans"][60]["hierarchical_polish"]["segments"] = {**seg, "planned_budget": 60.0}
    assert "ladder" not in _budget_use_sentences(res)[0]


@pytest.mark.parametrize("retries,statuses,calls,kept", [
    (0, {0.8: "graph_fallback"}, [0.8], 0.8),                              # off
    (2, {0.8: "refined"}, [0.8], 0.8),                                     # no fallback: no retry
    (2, {0.8: "graph_fallback", 0.9: "refined"}, [0.8, 0.9], 0.9),         # stops at the first non-fallback
    (2, {0.8: "graph_fallback", 0.9: "graph_fallback", 0.95: "graph_fallback"}, [0.8, 0.9, 0.95], 0.9),
])
def test_the_fraction_retry_plans_again_on_a_fallback_and_keeps_the_lowest_j(monkeypatch, retries, statuses,
                                                                              calls, kept):
    """On status graph_fallback the method plans again with graph.budget_fraction halfway to 1,
    at most fallback_fraction_retries times while it still falls back; the lowest J is kept."""
    import pipeline.planning.refinement as ref
    from pipeline.planning.ladder import with_fraction_retry

    seen = []

    def plan_once(sc, params):
        f = params.graph.budget_fraction
        seen.append(f)
        return PlanResult(path=np.array([[f, 0.0], [0.0, 0.0]]), status=statuses[f],
                          stages={"graph": {"length": 1.0}, "timings": {"graph_s": 0.01},
                                  "anytime": [[0.1, 9.0, "graph"], [0.2, 10 * f, "refinement"]]})

    j_of_fraction = {0.8: 8.0, 0.9: 5.0, 0.95: 6.0}
    monkeypatch.setattr(ref, "route_objective", lambda sc, path: j_of_fraction[round(float(path[0, 0]), 6)])
    params = PlannerParams().with_overrides({"refinement": {"fallback_fraction_retries": retries},
                                             "graph": {"budget_fraction": 0.8}})
    out = with_fraction_retry(plan_once, _corridor(4.0), params)
    assert seen == pytest.approx(calls)
    assert out.path[0, 0] == pytest.approx(kept) and out.status == statuses[kept]
    if len(calls) == 1:
        assert "fraction_retry" not in out.stages
        return
    rec = out.stages["fraction_retry"]
    assert [r["budget_fraction"] for r in rec["runs"]] == pytest.approx(calls)
    assert rec["runs"][rec["kept"]]["objective"] == 5.0
    assert all(r["end_s"] >= r["start_s"] and r["timings"] == {"graph_s": 0.01} for r in rec["runs"])
    assert out.stages["timings"] == {"graph_s": 0.01}
    log = out.stages["anytime"]
    assert [e[0] for e in log] == sorted(e[0] for e in log)            # one clock over every run
    assert log[-1][1:] == [5.0, "fraction_retry"]
    assert all(b[1] <= a[1] for a, b in zip(log, log[1:]))              # best so far never rises


def test_the_fraction_retry_lifts_a_fallback_among_many_small_obstacles():
    """Scaling instance with 2,000 obstacles (seed 0): at budget_fraction 0.8 the refined route
    lost to the full-budget graph route and hierarchical returned that graph route; the retry
    at 0.9 refines a route below it. With IPOPT's quality-function barrier oracle, the one this
    instance was found with: under the default loqo oracle the retry at 0.9 falls back as well
    (docs/scaling.md), and the test is of the retry, not of one instance's luck."""
    from pipeline.experiments.scaling import scaled_instance
    from pipeline.planning.registry import plan

    sc = scaled_instance(0, n_vertices=11, n_obstacles=2000, n_test_points=35, n_measurements=60)
    got = plan(sc, "hierarchical", PlannerParams().with_overrides({"refinement": {"mu_oracle": "quality-function"}}))
    first, *retries = got["stages"]["fraction_retry"]["runs"]     # first: the run without the retry
    assert first["budget_fraction"] == 0.8 and first["status"] == "graph_fallback"
    assert [r["budget_fraction"] for r in retries] == [0.9]
    assert got["feasible"] and got["status"] != "graph_fallback"
    assert got["objective"] == pytest.approx(retries[0]["objective"]) and got["objective"] < first["objective"]


def test_chain_anytime_puts_every_plan_on_one_clock_and_holds_the_best_so_far():
    """Each plan's entries are shifted by its start (never back in time), tagged, and carry
    the lowest J held so far; the last entry is the route returned."""
    from pipeline.planning.ladder import chain_anytime

    log = chain_anytime([(0.0, [[0.1, 9.0, "graph"], [0.5, 7.0, "refinement"]], ""),
                         (0.3, [[0.1, 8.0, "graph"], [0.4, 6.0, "refinement"]], "half_budget:")],
                        2.0, 6.5, "ladder")
    assert log == [[0.1, 9.0, "graph"], [0.5, 7.0, "refinement"], [0.6, 7.0, "half_budget:graph"],
                   [0.9, 6.0, "half_budget:refinement"], [2.0, 6.0, "ladder"]]
    assert chain_anytime([(0.0, [], "")], 1.0, 3.0, "x") == [[1.0, 3.0, "x"]]
