"""Degenerate problems have defined answers; solver faults degrade to verified routes."""
import copy

import numpy as np
import pytest

from pipeline.core.evaluation import LENGTH_RTOL
from pipeline.core.geometry import CONTACT_TOL, segments_collide
from pipeline.core.scenario import scenario_from_dict
from pipeline.planning.registry import plan
from pipeline.planning.params import PlannerParams

from tests.conftest import BASE

FAST = PlannerParams().with_overrides({"cmaes": {"max_iter": 20}, "direct_ipopt": {"max_iter": 30},
                                       "cmaes_warm": {"max_evals": 200}, "direct_ipopt_warm": {"max_iter": 30}})
METHODS = ["graph", "hierarchical", "direct_ipopt", "cmaes", "direct_ipopt_warm", "cmaes_warm",
           "hierarchical_no_allocation", "hierarchical_no_pruning", "hierarchical_no_graph"]
#: methods that always end with a verified route (the graph route is their floor)
GRAPH_FLOOR = ("graph", "hierarchical", "direct_ipopt_warm", "cmaes_warm", "hierarchical_no_allocation",
               "hierarchical_no_pruning")


def _scen(**changes):
    d = copy.deepcopy(BASE)
    d.update(changes)
    return scenario_from_dict(d)


def _geometry_violations(s, path) -> set:
    """The budget, domain and obstacle rules a polyline breaks, computed here from the geometry."""
    path = np.asarray(path, float)
    out = set()
    if np.sum(np.hypot(*np.diff(path, axis=0).T)) > s.budget * (1 + LENGTH_RTOL):
        out.add("budget")
    d = s.domain
    if np.any((path[:, 0] < d.xmin - CONTACT_TOL) | (path[:, 0] > d.xmax + CONTACT_TOL)
              | (path[:, 1] < d.ymin - CONTACT_TOL) | (path[:, 1] > d.ymax + CONTACT_TOL)):
        out.add("domain")
    if np.any(segments_collide(s.obstacles, path[:-1], path[1:], CONTACT_TOL)):
        out.add("obstacles")
    return out


def _assert_verdict_is_true(s, r):
    """``feasible`` is never wrong: a feasible route breaks no rule, a rejected one names
    exactly the geometric rules it breaks (and at least one rule)."""
    broken = _geometry_violations(s, r["path"])
    named = set(r["verification"]["violations"])
    if r["feasible"]:
        assert not broken and not named, (r["status"], broken, named)
    else:
        assert named, r["status"]
        assert broken == named & {"budget", "domain", "obstacles"}, (r["status"], broken, named)


DEGENERATE = {
    "start_equals_goal": dict(goal=[0.5, 0.5]),
    "budget_equals_shortest_path": dict(budget=float(1.5 + np.hypot(1.5, 1.5) + 1.5)),   # 0 -> 1 -> 2 -> 5
    "single_test_point": dict(test_points=[[1.0, 1.0]]),
    "no_obstacles": dict(obstacles=[]),
    "single_edge_graph": dict(obstacles=[], graph={"vertices": [[0.5, 0.5], [3.5, 3.5]], "edges": [[0, 1]]}),
}


@pytest.mark.parametrize("case", sorted(DEGENERATE))
@pytest.mark.parametrize("method", METHODS)
def test_degenerate_cases_give_verified_routes(case, method):
    s = _scen(**DEGENERATE[case])
    r = plan(s, method, FAST)
    if method in GRAPH_FLOOR or case in ("start_equals_goal", "single_edge_graph", "no_obstacles"):
        assert r["feasible"], (case, method, r["status"], r["verification"])
    # a baseline that misses at 20-30 iterations: a clear rejection, never a wrong "feasible"
    _assert_verdict_is_true(s, r)
    assert np.allclose(r["path"][0], s.start) and np.allclose(r["path"][-1], s.goal)
    if case == "start_equals_goal" and method != "hierarchical_no_graph":
        assert r["length"] > 0.5, (method, r["status"])      # a closed route, not the zero-length one
    if case == "budget_equals_shortest_path" and r["feasible"]:
        assert r["length"] <= s.budget * (1 + LENGTH_RTOL)


def test_round_trip_plans_a_closed_route_that_beats_staying_put():
    """start == goal: the graph stage's best closed route, refined; J below the
    zero-length route's (the prior variance less one station's worth)."""
    s = _scen(goal=[0.5, 0.5])
    g = plan(s, "graph", FAST)
    h = plan(s, "hierarchical", FAST)
    assert g["stages"]["graph"]["stats"]["round_trip"]
    assert g["stages"]["graph"]["path_vertices"][0] == g["stages"]["graph"]["path_vertices"][-1]
    assert h["feasible"] and h["status"] == "refined" and h["length"] <= s.budget * (1 + LENGTH_RTOL)
    assert h["objective"] <= g["objective"] < plan(s, "hierarchical_no_graph", FAST)["objective"]
    assert plan(s, "hierarchical_no_graph", FAST)["status"] == "trivial"


# --------------------------------------------------------------------------- solver faults

def test_allocation_iteration_limit_and_raise(monkeypatch, scenario):
    import pipeline.planning.allocation as al

    p = FAST.with_overrides({"allocation": {"max_iter": 1}})
    r = plan(scenario, "hierarchical", p)
    assert r["feasible"] and r["stages"]["allocation"]["status"] == "Maximum_Iterations_Exceeded"

    def broken(*a, **k):
        def solve(**kw):
            raise RuntimeError("Error in Function::call for 'allocation'")
        return solve

    monkeypatch.setattr(al, "_allocation_solver", broken)
    r = plan(scenario, "hierarchical", FAST)
    assert r["feasible"] and r["stages"]["allocation"]["status"].startswith("error:RuntimeError")
    assert not r["stages"]["allocation"]["success"]


def test_refinement_iteration_limit_raise_and_time_limit(monkeypatch, scenario):
    p = FAST.with_overrides({"refinement": {"max_iter": 1}})
    r = plan(scenario, "hierarchical", p)
    assert r["feasible"]
    segs = r["stages"]["refinement"]["segments"]
    assert all(s["status"] in ("Maximum_Iterations_Exceeded", "") for s in segs)

    r = plan(scenario, "hierarchical", FAST.with_overrides({"refinement": {"time_limit_s": 0.0}}))
    assert r["feasible"] and set(r["stages"]["refinement"]["fallbacks"].values()) <= {"time_limit", "no_slack"}
    assert "time_limit" in r["stages"]["refinement"]["fallbacks"].values()

    from pipeline.planning import spline_nlp

    def boom(self, *a, **k):
        raise RuntimeError("IPOPT exploded")

    monkeypatch.setattr(spline_nlp.SplineNLP, "solve", boom)
    r = plan(scenario, "hierarchical", FAST)
    assert r["feasible"]
    reasons = set(r["stages"]["refinement"]["fallbacks"].values())
    assert any(x.startswith("solver_error:RuntimeError") for x in reasons)


def test_direct_ipopt_faults_degrade(monkeypatch):
    s = _scen(obstacles=[{"type": "circle", "center": [3.2, 0.8], "radius": 0.3}])  # straight line free
    r = plan(s, "direct_ipopt", FAST.with_overrides({"direct_ipopt": {"max_iter": 1}}))
    assert r["feasible"], r["verification"]
    from pipeline.planning import spline_nlp

    monkeypatch.setattr(spline_nlp.SplineNLP, "solve", lambda self, *a, **k: (_ for _ in ()).throw(RuntimeError("x")))
    r = plan(s, "direct_ipopt", FAST)
    assert r["feasible"] and r["status"] == "fallback_straight_line"
    assert r["stages"]["fallback"]["reason"].startswith("error: RuntimeError")


def test_fault_without_verified_fallback_is_reported(monkeypatch, scenario):
    """Straight line through the square: no verified fallback; the route says why (exit 3 in the CLI)."""
    from pipeline.planning import spline_nlp

    monkeypatch.setattr(spline_nlp.SplineNLP, "solve", lambda self, *a, **k: (_ for _ in ()).throw(RuntimeError("x")))
    r = plan(scenario, "direct_ipopt", FAST)
    assert not r["feasible"] and r["status"] == "failed" and "RuntimeError" in r["stages"]["fault"]["reason"]


def test_cmaes_penalty_left_degrades(scenario):
    """One iteration leaves penalty: the best penalty-free candidate (if any) is used, else the
    verifier's rejection (or a verified fallback) says so; never a wrong ``feasible``."""
    r = plan(scenario, "cmaes", FAST.with_overrides({"cmaes": {"max_iter": 1}}))
    stages = r["stages"].get("original_stages", r["stages"])
    assert "best_penalty_free_used" in stages["cmaes"]
    _assert_verdict_is_true(scenario, r)


def test_cmaes_rejected_route_falls_back(monkeypatch):
    import pipeline.planning.baselines as bl
    from pipeline.core.routes import PlanResult

    s = _scen(obstacles=[{"type": "circle", "center": [3.2, 0.8], "radius": 0.3}])
    monkeypatch.setattr(bl, "plan_cmaes", lambda sc, p: PlanResult(
        np.array([sc.start, [-5.0, 0.0], sc.goal]), "penalised_maxiter", {"cmaes": {"penalty_part": 1.0}}))
    r = plan(s, "cmaes", FAST)
    assert r["feasible"] and r["status"] == "fallback_straight_line"
    assert "domain" in r["stages"]["fallback"]["original_violations"]


@pytest.mark.parametrize("method", ["bnb", "bnb_dfs", "miqp"])
def test_graph_time_limit_zero(method, scenario):
    p = FAST.with_overrides({"graph": {"method": method, "time_limit_s": 1e-9}})
    r = plan(scenario, "graph", p)
    assert r["feasible"], r["status"]
    g = r["stages"]["graph"]
    assert "gap" in g and "status" in g


def test_nlp_memory_guard(scenario):
    from pipeline.core.errors import PipelineError
    from pipeline.planning.registry import plan as plan_

    p = FAST.with_overrides({"direct_ipopt": {"max_nlp_gb": 1e-6}})
    with pytest.raises(MemoryError, match=r"direct_ipopt: the NLP would need about .* GiB"):
        plan_(scenario, "direct_ipopt", p)
    from pipeline.planning.nlp_memory import estimate_nlp_bytes
    from pipeline.planning.spline_nlp import SplineShape

    big = SplineShape(n_control=14, degree=3, n_samples=60, n_obs=200, n_length=600, n_test=30,
                      n_circles=0, polygons=((3, 107), (4, 73), (5, 55), (6, 53), (7, 24), (8, 18), (9, 3),
                                             (10, 6), (11, 1), (12, 1)),   # the Arctic's 341 pieces
                      polygon_form="lse", hessian="limited-memory", length_form="energy", backend="mx")
    assert 10 * 2**30 < estimate_nlp_bytes(big) < 18 * 2**30     # measured build: ~12 GB
    # the composed backend calls cached per-row functions: the faces do not multiply the graph
    # (the Arctic plan stage with it peaks at ~0.5 GiB), so only the objective part is counted
    import dataclasses

    composed = dataclasses.replace(big, backend="composed", n_control=28)
    assert estimate_nlp_bytes(composed) < 2**30 < estimate_nlp_bytes(dataclasses.replace(big, n_control=28))
    assert not issubclass(MemoryError, PipelineError)


def test_fallback_can_be_switched_off(monkeypatch):
    import pipeline.planning.baselines as bl
    from pipeline.core.routes import PlanResult

    s = _scen(obstacles=[{"type": "circle", "center": [3.2, 0.8], "radius": 0.3}])
    monkeypatch.setattr(bl, "plan_cmaes", lambda sc, p: PlanResult(
        np.array([sc.start, [-5.0, 0.0], sc.goal]), "penalised_maxiter", {}))
    r = plan(s, "cmaes", FAST, fallback=False)
    assert not r["feasible"] and r["status"] == "penalised_maxiter"


def test_refinement_time_limit_in_parallel(scenario):
    from pipeline.planning.refinement import _run_segments

    cfg = PlannerParams().refinement
    u, v = np.array([0.5, 0.5]), np.array([2.0, 0.5])
    tasks = [(i, u, v, 2.0, scenario, 4, cfg) for i in range(3)]
    segs = _run_segments(tasks, 2, time_limit_s=0.0)
    assert [s.reason for s in segs] == ["time_limit"] * 3 and not any(s.refined for s in segs)


@pytest.mark.parametrize("case", sorted(DEGENERATE))
@pytest.mark.parametrize("method", ["hierarchical_coupled", "hierarchical_polish"])
def test_degenerate_cases_new_variants(case, method):
    r = plan(_scen(**DEGENERATE[case]), method, FAST, fallback=False)
    assert r["feasible"], (case, method, r["status"], r["verification"]["violations"], r["stages"].get("fault"))


@pytest.mark.parametrize("n_samples", [2, 3])
def test_polish_with_fewer_samples_than_segments(scenario, n_samples):
    r = plan(scenario, "hierarchical_polish", FAST.with_overrides({"polish": {"n_samples": n_samples}}),
             fallback=False)
    assert r["feasible"] and "fault" not in r["stages"]


@pytest.mark.parametrize("method", ["hierarchical_coupled", "hierarchical_polish"])
def test_new_variants_fall_back_to_the_graph_route(monkeypatch, scenario, method):
    import pipeline.planning.coupled as co
    import pipeline.planning.polish as po

    def boom(*a, **k):
        raise RuntimeError("injected")

    monkeypatch.setattr(co, "coupled_sweeps", boom)
    monkeypatch.setattr(po, "polish_segments", boom)
    monkeypatch.setattr(po, "coupled_route", boom)
    r = plan(scenario, method, FAST.with_overrides({"polish": {"start": "coupled"}}))
    assert r["feasible"] and r["status"] == "fallback_graph"
    assert "RuntimeError" in r["stages"]["fallback"]["reason"]


def test_polish_never_samples_more_than_the_route_measures(scenario_dict):
    """polish.n_samples is a cap: a route of 12 measurements is polished with 12 samples
    (more would credit the route with information it never gathers)."""
    d = dict(scenario_dict, n_measurements=12)
    r = plan(scenario_from_dict(d), "hierarchical_polish",
             FAST.with_overrides({"polish": {"n_samples": 60}}), fallback=False)
    rounds = r["stages"]["polish"]["rounds"]
    assert rounds and all(rec["n_samples"] <= 12 for rec in rounds if "n_samples" in rec)
    assert any("n_samples" in rec for rec in rounds)
