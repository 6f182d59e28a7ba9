"""Conditioned segment objective, retries/redistribution, coupled and polish methods."""
import numpy as np
import pytest

from pipeline.core.evaluation import LENGTH_RTOL
from pipeline.core.gp import SEKernel, posterior_trace
from pipeline.planning.registry import plan
from pipeline.planning.bspline import basis_matrix
from pipeline.planning.spline_nlp import conditioned_objective_piece, conditioning_parameters
from pipeline.planning.params import PlannerParams

DEFAULTS = PlannerParams()


@pytest.mark.parametrize("form", ["callback", "sx"])
def test_conditioned_objective_is_exact_posterior_trace(rng, form):
    k = SEKernel(0.35, 10.0, 0.1)
    ctrl, t, others = rng.uniform(0, 3, (5, 2)), rng.uniform(0, 3, (9, 2)), rng.uniform(0, 3, (11, 2))
    n, n_act = 8, 5
    w = np.zeros(n)
    w[:n_act] = 1
    b = np.zeros((n, 5))
    b[:n_act] = basis_matrix(5, 3, (np.arange(n_act) + 0.5) / n_act)
    f = conditioned_objective_piece(5, n, len(t), 16, form)
    z, p, q, c = conditioning_parameters(k, others, t, 16)
    got = float(f(ctrl, [0.35, 10.0, 0.1], t, np.ones(len(t)), w, b, z, p, q, c))
    assert abs(got - posterior_trace(k, np.vstack([others, b[:n_act] @ ctrl]), t)) < 1e-8
    # weighted: Q and c built with the weights, the piece given their square roots
    tw = rng.uniform(0.1, 3.0, len(t))
    z, p, q, c = conditioning_parameters(k, others, t, 16, test_weights=tw)
    got = float(f(ctrl, [0.35, 10.0, 0.1], t, np.sqrt(tw), w, b, z, p, q, c))
    assert abs(got - posterior_trace(k, np.vstack([others, b[:n_act] @ ctrl]), t, tw)) < 1e-8


def test_new_methods_verified_and_not_worse(scenario):
    graph = plan(scenario, "graph", DEFAULTS)
    hier = plan(scenario, "hierarchical", DEFAULTS)
    coupled = plan(scenario, "hierarchical_coupled", DEFAULTS)
    polish = plan(scenario, "hierarchical_polish", DEFAULTS)
    for r in (hier, coupled, polish):
        assert r["feasible"], r["verification"]
        assert r["objective"] <= graph["objective"] + 1e-9
    assert "redistribution" in hier["stages"] and "selected" in hier["stages"]
    assert "coupled" in coupled["stages"] and "polish" in polish["stages"]


def test_polish_from_hierarchical_never_worse_than_hierarchical(scenario):
    hier = plan(scenario, "hierarchical", DEFAULTS)
    polish = plan(scenario, "hierarchical_polish", DEFAULTS)
    assert polish["feasible"] and polish["objective"] <= hier["objective"] + 1e-9


def test_a_failed_polish_falls_back_to_the_hierarchical_route(monkeypatch, scenario):
    """The polish starts from fewer redistribution rounds than hierarchical runs; when it
    fails, the skipped rounds are run, so the route is hierarchical's (not the less refined
    start, nor the graph route when that start is worse than it)."""
    import pipeline.planning.polish as pol

    # every segment re-solved each round (no minimum share), so hierarchical runs more rounds
    # on this map than the polish starts from
    params = DEFAULTS.with_overrides({"refinement": {"redistribute_min_share": 0.0}})
    hier = plan(scenario, "hierarchical", params)
    kept = [r["accepted"] for r in hier["stages"]["redistribution"]]
    assert params.polish.redistribute_rounds < len(kept) and all(kept[:params.polish.redistribute_rounds])
    monkeypatch.setattr(pol, "polish_segments", lambda *a, **k: (None, {"accepted": False}))
    failed = plan(scenario, "hierarchical_polish", params)
    assert failed["feasible"] and failed["status"] == "unpolished"
    assert failed["objective"] == pytest.approx(hier["objective"], rel=1e-9)
    assert [r["round"] for r in failed["stages"]["redistribution"]] == list(range(len(kept)))
    assert "more redistribution round" in failed["stages"]["polish"]["after_failure"]


def test_polish_from_coupled_start(scenario):
    p = DEFAULTS.with_overrides({"polish": {"start": "coupled"}})
    coupled = plan(scenario, "hierarchical_coupled", p)
    polish = plan(scenario, "hierarchical_polish", p)
    assert "coupled" in polish["stages"] and polish["feasible"]
    assert polish["objective"] <= coupled["objective"] + 1e-9


def test_refit_keeps_ends_and_curve():
    from pipeline.planning.polish import _warm_controls
    from pipeline.planning.refinement import SegmentResult
    from pipeline.planning.bspline import evaluate_spline

    cp = np.array([[0, 0], [0.5, 1.0], [1.5, 1.2], [2.5, 0.4], [3, 0]], float)
    seg = SegmentResult(0, cp, 4.0, 4.0, True, None, "", 0, 0.0, 0.0, 4, 0, 0, 0.0, cp)
    new = _warm_controls(seg, cp[0], cp[-1], 9, 5, 3)
    assert new.shape == (9, 2) and np.allclose(new[[0, -1]], cp[[0, -1]])
    s = np.linspace(0, 1, 101)
    assert np.max(np.abs(evaluate_spline(new, 3, s) - evaluate_spline(cp, 3, s))) < 0.02
    straight = SegmentResult(0, cp[[0, -1]], 3.0, 3.0, False, "collision", "", 0, 0.0, 0.0, 4, 0, 0, np.nan)
    line = _warm_controls(straight, cp[0], cp[-1], 5, 5, 3)
    assert np.allclose(line[:, 1], 0.0)


def test_polish_control_count():
    from pipeline.planning.polish import polish_control_count
    from pipeline.planning.params import PolishParams

    pc = PolishParams(control_spacing=1.0, max_control=12)
    assert polish_control_count(pc, 0.5, 5, 0.35) == 5          # never fewer than the refinement's
    assert polish_control_count(pc, 2.0, 5, 0.35) == 7          # ceil(2.0 / 0.35) + 1
    assert polish_control_count(pc, 100.0, 5, 0.35) == 12       # capped
    assert polish_control_count(PolishParams(control_spacing=0.0), 9.0, 5, 0.35) == 5


def test_free_junctions_move_within_their_box_and_route_verifies():
    from pipeline.experiments.layouts import random_layout
    from pipeline.experiments.synthetic import synthetic_instance

    scen = synthetic_instance(random_layout(7, "open", n_measurements=60), 7000, n_test_points=35,
                              n_measurements=60, min_separation=1.0)
    r = plan(scen, "hierarchical_polish", DEFAULTS)
    pol = r["stages"]["polish"]
    assert r["feasible"] and pol["accepted"] and r["length"] <= scen.budget * (1 + LENGTH_RTOL)
    assert pol["objective_after"] < pol["objective_before"]
    verts = np.asarray(scen.graph.vertices, float)
    path = np.asarray(r["path"], float)
    h = DEFAULTS.polish.junction_step * scen.kernel.lengthscale * DEFAULTS.polish.rounds
    vertex_path = r["stages"]["graph"]["path_vertices"]
    inner = verts[np.asarray(vertex_path[1:-1], int)]
    # each inner graph vertex has a route point within the rounds' junction boxes
    for p in inner:
        assert np.min(np.max(np.abs(path - p), axis=1)) <= h + 1e-9
    assert pol["rounds"][0]["free_junctions"] == len(inner)


def test_polish_without_freedom_keeps_junctions(scenario):
    p = DEFAULTS.with_overrides({"polish": {"free_junctions": False, "control_spacing": 0.0, "rounds": 1}})
    r = plan(scenario, "hierarchical_polish", p)
    assert r["feasible"]
    rec = r["stages"]["polish"]["rounds"][0]
    assert rec.get("free_junctions", 0) == 0


@pytest.mark.parametrize("sweeps,expected", [(True, "never"), (False, "underway")])
def test_coupled_sweeps_start_from_a_refinement_that_keeps_unused_budget(monkeypatch, scenario, sweeps, expected):
    """The sweeps hand the unused budget out themselves, so the refinement they start from
    uses coupled.redistribute_straight; without sweeps (plain hierarchical) the refinement's own."""
    import pipeline.planning.coupled as coupled

    seen = []
    real = coupled.refine_segments

    def spy(scen, params, *a, **k):
        seen.append(params.refinement.redistribute_straight)
        return real(scen, params, *a, **k)

    monkeypatch.setattr(coupled, "refine_segments", spy)
    coupled.coupled_route(scenario, PlannerParams(), sweeps=sweeps)
    assert seen == [expected]


def _tube_obstacle(monkeypatch, tube: float) -> dict:
    """A fake obstacle for the polish's exact check: every chord with an end farther than ``tube``
    from the polish's start route collides. Returns ``{"path": start route, densely}`` (filled on
    the first polish call: points 0.005 apart at most)."""
    import pipeline.planning.polish as pol
    from pipeline.core.evaluation import arc_length_samples
    from pipeline.core.geometry import segments_collide

    start = {}
    real_polish = pol.polish_segments

    def capture(scenario_, params_, segs, *a, **k):
        if "path" not in start:
            poly = np.vstack([s.polyline for s in segs])
            n = int(np.sum(np.linalg.norm(np.diff(poly, axis=0), axis=1)) / 0.005) + 2
            start["path"] = np.vstack([poly, arc_length_samples(poly, n)])
        return real_polish(scenario_, params_, segs, *a, **k)

    def fake_collide(obstacles, a, b, tol):
        hit = segments_collide(obstacles, a, b, tol)
        pts = np.vstack([a, b[-1:]])
        far = np.min(np.linalg.norm(pts[:, None, :] - start["path"][None, :, :], axis=2), axis=1) > tube
        return hit | far[:-1] | far[1:]

    monkeypatch.setattr(pol, "polish_segments", capture)
    monkeypatch.setattr(pol, "segments_collide", fake_collide)
    return start


def _max_distance(path, reference) -> float:
    """Largest distance from a point of ``path`` (k, 2) to the points of ``reference`` (m, 2)."""
    path = np.asarray(path, float)
    return float(np.max(np.min(np.linalg.norm(path[:, None, :] - reference[None, :, :], axis=2), axis=1)))


def _rejected_in_tube(monkeypatch, scenario, on: dict, off: dict) -> dict:
    """Plan ``hierarchical_polish`` (one round, two attempts, polish overrides ``on``) with the fake
    tube obstacle of :func:`_tube_obstacle`: both attempts are rejected for collisions, the round is
    still accepted with a lower J, inside the tube; with ``off`` on top the round is rejected.
    Returns the accepted round's record."""
    tube = 0.05
    start = _tube_obstacle(monkeypatch, tube)
    p = DEFAULTS.with_overrides({"polish": {"rounds": 1, "attempts": 2, **on}})
    r = plan(scenario, "hierarchical_polish", p)
    pol_info = r["stages"]["polish"]
    rnd = pol_info["rounds"][0]
    assert [a.get("reason") for a in rnd["attempts"]] == ["collision", "collision"]
    assert rnd["accepted"]
    assert r["feasible"] and pol_info["objective_after"] < pol_info["objective_before"]
    assert _max_distance(r["path"], start["path"]) <= tube + 1e-9
    r0 = plan(scenario, "hierarchical_polish", p.with_overrides({"polish": off}))
    assert not r0["stages"]["polish"]["rounds"][0]["accepted"]
    return {**rnd, "objective_after": pol_info["objective_after"]}


def test_a_rejected_polish_point_is_pulled_back_toward_its_start(monkeypatch, scenario):
    """``polish.backtrack``: when the exact check rejects the NLP's point (here a fake obstacle:
    everything farther than ``tube`` from the start route), the points 1/2, 1/4, ... of the way
    from the start are tried; the first that passes and lowers J is kept, inside the tube; off,
    the same rejections end the round without a route."""
    rnd = _rejected_in_tube(monkeypatch, scenario, {"backtrack": 8, "iterate_step": 0}, {"backtrack": 0})
    assert 0 < rnd["backtrack"] < 1


def test_a_rejected_polish_attempt_keeps_its_best_iterate_that_passes(monkeypatch, scenario):
    """``polish.iterate_step``: when the exact check rejects the NLP's last point (the fake tube
    obstacle), the attempt's IPOPT iterates are checked the same way and the one of lowest J that
    passes is kept, inside the tube; without it the round is rejected."""
    rnd = _rejected_in_tube(monkeypatch, scenario, {"backtrack": 0, "iterate_step": 1}, {"iterate_step": 0})
    assert rnd["iterate"] >= 0 and "backtrack" not in rnd
    checks = [a["iterates"] for a in rnd["attempts"]]
    assert all(c["checked"] == c["recorded"] > 0 for c in checks) and any(c["passed"] for c in checks)
    assert np.isclose(rnd["objective_after"], min(c.get("objective", np.inf) for c in checks))


@pytest.mark.parametrize("cap_retry", [True, False])
def test_an_attempt_capped_over_its_margin_is_continued(monkeypatch, scenario, cap_retry):
    """``polish.cap_retry``: an attempt that stops at ``polish.max_iter`` with a segment over its
    margin (here made so: the first attempt's polylines get a long detour) is continued by the
    next attempt at the same clearance, which is accepted; off, that attempt ends the round."""
    import types

    import pipeline.planning.polish as pol

    calls = {"n": 0}
    real_guarded = pol.interrupts.guarded

    def guarded(solver, **kw):
        calls["n"] += 1
        return real_guarded(solver, **kw)

    real_dense = pol.dense_polyline

    def dense(ctrl, degree, n):
        poly = real_dense(ctrl, degree, n)
        if calls["n"] == 1:                 # the first attempt: a detour of 10 units
            poly = np.vstack([poly[:1], poly[:1] + [5.0, 0.0], poly])
        return poly

    monkeypatch.setattr(pol, "interrupts", types.SimpleNamespace(guarded=guarded))
    monkeypatch.setattr(pol, "dense_polyline", dense)
    p = DEFAULTS.with_overrides({"polish": {"rounds": 1, "attempts": 3, "max_iter": 3, "backtrack": 0,
                                            "cap_retry": cap_retry}})
    r = plan(scenario, "hierarchical_polish", p)
    rnd = r["stages"]["polish"]["rounds"][0]
    first = rnd["attempts"][0]
    assert (first["status"], first["reason"]) == ("Maximum_Iterations_Exceeded", "segment_over_margin")
    assert r["feasible"]
    if cap_retry:
        assert len(rnd["attempts"]) == 2 and rnd["accepted"]
        assert rnd["attempts"][1]["clearance"] == first["clearance"] and "reason" not in rnd["attempts"][1]
    else:
        assert len(rnd["attempts"]) == 1 and not rnd["accepted"]


def test_polish_obstacle_samples_follow_the_obstacles_width():
    from pipeline.core.geometry import Circle
    from pipeline.planning.polish import spacing_samples

    wide = [Circle(np.zeros(2), 0.2)] * 3             # width 0.4: 40 samples over 2 units are 0.05 apart
    narrow = [Circle(np.zeros(2), 0.01)] * 3          # width 0.02: samples at most 0.01 apart
    assert spacing_samples(wide, [0, 1, 2], 2.0, 40, 0.5) == 40
    n = spacing_samples(narrow, [0, 1, 2], 2.0, 40, 0.5)
    assert n == 320 and 2.0 / (n - 1) <= 0.01 < 2.0 / (n / 2 - 1)
    assert spacing_samples(narrow, [0, 1, 2], 2.0, 40, 0.0) == 40     # off
    assert spacing_samples(narrow, [], 2.0, 40, 0.5) == 40            # nothing kept
    assert spacing_samples(narrow, [0], 1e6, 40, 0.5) == 640          # at most 16 x n_obs


def _retraced_start(monkeypatch):
    """Make the polish's refined start worse than the graph routes: every segment straight, and
    the first one retraces its edge four times (collision-free, but most measurements bunch there)."""
    import dataclasses

    import pipeline.planning.polish as pol

    real = pol.coupled_route

    def coupled(scenario, params, **kw):
        segs, u, v, stages = real(scenario, params, **kw)
        out = []
        for e, s in enumerate(segs):
            a, b = np.asarray(u[e], float), np.asarray(v[e], float)
            poly = np.vstack([a, b, a, b, a, b]) if e == 0 else np.vstack([a, b])
            out.append(dataclasses.replace(s, polyline=poly, length=float(np.sum(np.linalg.norm(
                np.diff(poly, axis=0), axis=1))), refined=False, control_points=None))
        return out, u, v, stages

    monkeypatch.setattr(pol, "coupled_route", coupled)


@pytest.mark.parametrize("graph_start", [True, False])
def test_polish_also_starts_from_a_graph_route_that_beats_the_refined_one(monkeypatch, scenario, graph_start):
    """``polish.graph_start``: with a refined start worse than a graph route of the safeguard,
    that graph route (straight segments at its vertices) is polished too and the polished route
    of lower J is kept; the full-budget graph search runs once; off, only the refined start."""
    import pipeline.planning.refinement as ref

    _retraced_start(monkeypatch)
    searches = {"n": 0}
    real_candidates = ref.graph_candidates

    def counted(*a, **k):
        searches["n"] += 1
        return real_candidates(*a, **k)

    monkeypatch.setattr(ref, "graph_candidates", counted)
    monkeypatch.setattr("pipeline.planning.polish.graph_candidates", counted)
    p = DEFAULTS.with_overrides({"polish": {"graph_start": graph_start}})
    r = plan(scenario, "hierarchical_polish", p)
    pol, sel = r["stages"]["polish"], r["stages"]["selected"]
    assert r["feasible"], r["verification"]
    assert searches["n"] == 1
    if not graph_start:
        assert pol["start"] == "refined" and "starts" not in pol
        return
    refined, graph = pol["starts"]
    assert refined["start"] == "refined" and graph["start"] in ("graph_full_budget", "graph_stage")
    j_graph = sel["objective_graph"] if graph["start"] == "graph_full_budget" else sel["objective_graph_stage"]
    assert graph["objective_before"] == pytest.approx(j_graph, rel=1e-12)
    assert j_graph < pol["objective_refined"] == pytest.approx(refined["objective_before"], rel=1e-12)
    assert graph["accepted"] and graph["objective_after"] < j_graph
    kept = min((x for x in (refined, graph) if x["accepted"]), key=lambda x: x["objective_after"])
    assert pol["start"] == kept["start"] and r["objective"] == pytest.approx(kept["objective_after"], rel=1e-12)
    assert pol["runtime_s"] == pytest.approx(refined["runtime_s"] + graph["runtime_s"])
    assert r["status"] == "polished" and "graph_start" in [e[2] for e in r["stages"]["anytime"]]
    assert r["stages"]["timings"]["graph_start_s"] > 0


def test_graph_start_keeps_a_refined_route_that_is_not_worse(scenario):
    """Without the retraced segment the refined start on this map beats both graph routes, so
    the polish starts from it (and the polished route beats them too)."""
    r = plan(scenario, "hierarchical_polish", DEFAULTS)
    sel = r["stages"]["selected"]
    assert r["stages"]["polish"]["start"] == "refined"
    assert r["objective"] <= min(sel["objective_graph"], sel["objective_graph_stage"])


@pytest.mark.parametrize("max_growth", [None, 1.0])
def test_a_budget_far_above_the_route_offers_the_polish_at_most_max_growth(scenario, max_growth):
    """At budget 1e6 every curve could take any length: with ``max_growth`` null each segment gets
    16 x its obstacle samples (the cap, sized for a curve of length 1e6); with 1 it keeps the
    samples of a curve at most about twice its length, and the route still verifies."""
    import dataclasses

    big = dataclasses.replace(scenario, budget=1e6)
    p = PlannerParams().with_overrides({"refinement": {"budget_ladder": None},
                                        "polish": {"max_growth": max_growth, "rounds": 1}})
    r = plan(big, "hierarchical_polish", p)
    assert r["feasible"]
    n_obs = p.refinement.n_obs
    samples = r["stages"]["polish"]["rounds"][0]["obs_samples"]
    if max_growth is None:
        assert samples and all(n == 16 * n_obs for n in samples)
    else:
        assert samples and all(n < 16 * n_obs for n in samples)
