"""Stage (iii): ellipse lemma, pruning, refined-segment safety, fallbacks, the method."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.planning.params import PlannerParams
from pipeline.core.evaluation import evaluate_path, polyline_length
from pipeline.core.gp import SEKernel
from pipeline.planning.refinement import focal_sum_lower_bound, prune_obstacles, refine_graph_path, refine_segment
from pipeline.core.routes import finish_route
from pipeline.core.geometry import CONTACT_TOL, Circle, Domain, Polygon, segments_collide
from pipeline.core.graph import Graph
from pipeline.core.scenario import Scenario
from pipeline.planning.bspline import basis_matrix, evaluate_spline, straight_control_points

PARAMS = {
    "refinement": {
        "samples": "proportional", "n_min_samples": 4, "n_samples": 20, "n_obs": 40,
        "n_length": 200, "clearance": 1e-3, "lse_sharpness": 30.0, "length_rtol": 1e-7,
        "min_slack": 1e-6, "collision_retries": 1, "retry_clearance_factor": 10.0,
        "polygon_form": "lse", "length_form": "energy",
        "tol": 1e-6, "max_iter": 200, "n_jobs": 1, "prune": True,
    },
}


def _params(**refinement):
    return PlannerParams().with_overrides(PARAMS).with_overrides({"refinement": refinement})


def _square(x0, y0, w):
    return Polygon(np.array([[x0, y0], [x0 + w, y0], [x0 + w, y0 + w], [x0, y0 + w]]))


def small_scenario(extra_budget=0.8, n_test=15, seed=0) -> Scenario:
    """2 x 2 map, two obstacles near the path and one far away; a 4-vertex chain graph."""
    obstacles = (Circle(np.array([1.0, 0.5]), 0.2), _square(1.45, 0.9, 0.3), Circle(np.array([0.3, 1.7]), 0.1))
    verts = np.array([[0.2, 0.2], [1.0, 0.2], [1.8, 0.25], [1.8, 1.8]])
    edges = np.array([[0, 1], [1, 2], [2, 3], [0, 3]])
    rng = np.random.default_rng(seed)
    tests = []
    while len(tests) < n_test:
        p = rng.uniform(0.0, 2.0, 2)
        if all(o.signed_distance(p[None])[0] > 0 for o in obstacles):
            tests.append(p)
    length = float(np.sum(np.linalg.norm(np.diff(verts[:3], axis=0), axis=1))) + 1.55
    return Scenario(
        name="small", domain=Domain(0.0, 2.0, 0.0, 2.0), obstacles=obstacles,
        kernel=SEKernel(0.35, 10.0, 0.1), test_points=np.array(tests), start=verts[0].copy(),
        goal=verts[3].copy(), budget=length + extra_budget, n_measurements=30,
        graph=Graph(verts, edges),
    )


# --------------------------------------------------------------------------- ellipse lemma

@settings(max_examples=300, deadline=None)
@given(
    st.lists(st.floats(-3, 3), min_size=4, max_size=4),
    st.lists(st.floats(-3, 3), min_size=2, max_size=24),
    st.floats(0.0, 1.0),
)
def test_curves_within_length_stay_in_ellipse(ends, inner, slack):
    """Any polyline (and any spline's dense polyline) of length <= L lies in E(u, v, L)."""
    u, v = np.array(ends[:2]), np.array(ends[2:])
    pts = np.array(inner[: 2 * (len(inner) // 2)]).reshape(-1, 2)
    poly = np.vstack([u, pts, v])
    L = polyline_length(poly) + slack
    f = np.linalg.norm(poly - u, axis=1) + np.linalg.norm(poly - v, axis=1)
    assert np.all(f <= L * (1 + 1e-12) + 1e-12)
    if len(pts) >= 2:
        ctrl = np.vstack([u, pts, v])
        curve = evaluate_spline(ctrl, 3 if len(ctrl) >= 4 else len(ctrl) - 1, np.linspace(0, 1, 400))
        Lc = polyline_length(curve) + slack
        fc = np.linalg.norm(curve - u, axis=1) + np.linalg.norm(curve - v, axis=1)
        assert np.all(fc <= Lc * (1 + 1e-12) + 1e-12)


@settings(max_examples=150, deadline=None)
@given(
    st.floats(-2, 2), st.floats(-2, 2), st.floats(0.05, 1.0),
    st.integers(3, 7), st.floats(0, 6.3), st.booleans(),
)
def test_focal_sum_bound_is_a_lower_bound(cx, cy, r, k, phase, circle):
    """The pruning bound never exceeds the true minimum (dense interior sampling)."""
    u, v = np.array([-0.5, 0.0]), np.array([0.7, 0.3])
    c = np.array([cx, cy])
    if circle:
        ob = Circle(c, r)
    else:
        ang = phase + np.linspace(0, 2 * np.pi, k, endpoint=False)
        ob = Polygon(c + r * np.stack([np.cos(ang), np.sin(ang)], axis=1))
    g = np.linspace(-1, 1, 201)
    grid = c + r * np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)
    inside = grid[ob.signed_distance(grid) <= 0]
    if len(inside) == 0:
        return
    true_min_upper = float(np.min(np.linalg.norm(inside - u, axis=1) + np.linalg.norm(inside - v, axis=1)))
    assert focal_sum_lower_bound(ob, u, v) <= true_min_upper + 1e-12
    # so an obstacle meeting E(u, v, L) is never pruned
    assert len(prune_obstacles([ob], u, v, true_min_upper)) == 1


def test_pruning_drops_far_obstacles():
    sc = small_scenario()
    kept = prune_obstacles(sc.obstacles, np.array([0.2, 0.2]), np.array([1.0, 0.2]), 1.2)
    ids = {id(o) for o in kept}
    assert id(sc.obstacles[0]) in ids and id(sc.obstacles[2]) not in ids


# --------------------------------------------------------------------------- segments

def test_basis_rows_sum_to_one_and_straight_init_is_uniform():
    b = basis_matrix(5, 3, np.linspace(0, 1, 11))
    np.testing.assert_allclose(b.sum(axis=1), 1.0)
    u, v = np.array([0.0, 0.0]), np.array([2.0, 1.0])
    pts = evaluate_spline(straight_control_points(u, v, 5, 3), 3, np.linspace(0, 1, 11))
    np.testing.assert_allclose(pts, u + np.linspace(0, 1, 11)[:, None] * (v - u), atol=1e-12)


def test_refined_segment_meets_budget_and_clearance():
    sc = small_scenario()
    cfg = _params().refinement
    u, v = sc.graph.vertices[0], sc.graph.vertices[1]
    budget = 1.4
    seg = refine_segment(0, u, v, budget, sc, 8, cfg)
    assert seg.refined, seg.reason
    poly = seg.polyline
    assert len(poly) >= 50
    np.testing.assert_array_equal(poly[0], u)
    np.testing.assert_array_equal(poly[-1], v)
    assert polyline_length(poly) <= budget
    assert not segments_collide(sc.obstacles, poly[:-1], poly[1:], CONTACT_TOL).any()
    assert min(float(o.signed_distance(poly).min()) for o in sc.obstacles) >= 0.0
    assert sc.domain.contains(poly).all()
    # it bends towards information, i.e. it is no longer the straight edge
    assert polyline_length(poly) > np.linalg.norm(v - u) + 0.1


def test_pruning_does_not_change_the_optimum():
    sc = small_scenario()
    u, v = sc.graph.vertices[1], sc.graph.vertices[2]
    for budget in (0.95, 1.3):
        a = refine_segment(1, u, v, budget, sc, 8, _params(prune=True).refinement)
        b = refine_segment(1, u, v, budget, sc, 8, _params(prune=False).refinement)
        assert a.refined and b.refined
        assert a.n_obstacles_kept < b.n_obstacles_kept == 3
        assert a.nlp_objective == pytest.approx(b.nlp_objective, rel=1e-4)


def test_forced_solver_failure_falls_back_and_verifies(monkeypatch):
    import dataclasses

    from pipeline.planning import spline_nlp

    real = spline_nlp.SplineNLP.solve

    def failing(self, *args, **kwargs):
        return dataclasses.replace(real(self, *args, **kwargs), success=False, status="Restoration_Failed")

    monkeypatch.setattr(spline_nlp.SplineNLP, "solve", failing)
    sc = small_scenario()
    res = refine_graph_path(sc, _params(), [0, 1, 2, 3])
    fb = res.stages["refinement"]["fallbacks"]
    assert fb == {str(i): "solver:Restoration_Failed" for i in range(3)}
    route = finish_route(sc, "hierarchical", res, 0.0)
    assert route["feasible"], route["verification"]
    assert len(route["path"]) == 4


def test_iteration_limit_iterate_is_checked_then_used():
    sc = small_scenario()
    res = refine_graph_path(sc, _params(max_iter=3), [0, 1, 2, 3])
    segs = res.stages["refinement"]["segments"]
    assert all(s["status"] == "Maximum_Iterations_Exceeded" for s in segs)
    # every segment is either a checked iterate or a straight fallback with a check's reason
    for s in segs:
        assert s["refined"] or s["reason"] in ("collision", "over_length", "outside_domain")
    route = finish_route(sc, "hierarchical", res, 0.0)
    assert route["feasible"], route["verification"]


def test_hierarchical_route_verifies_and_beats_straight_edges():
    sc = small_scenario()
    params = _params()
    res = refine_graph_path(sc, params, [0, 1, 2, 3])
    route = finish_route(sc, "hierarchical", res, 0.0)
    assert route["feasible"], route["verification"]
    assert res.stages["refinement"]["n_refined"] == 3
    assert sum(res.stages["allocation"]["lengths"]) <= sc.budget
    j_graph, _ = evaluate_path(sc, sc.graph.vertices[[0, 1, 2, 3]])
    assert route["objective"] < j_graph


def test_plan_hierarchical_through_registry():
    from pipeline.planning.registry import plan

    sc = small_scenario()
    route = plan(sc, "hierarchical", _params())
    assert route["feasible"], route["verification"]
    assert "graph" in route["stages"] and "refinement" in route["stages"]
    assert route["path"][0] == list(sc.start) and route["path"][-1] == list(sc.goal)


def test_masked_cholesky_objective_equals_posterior_trace():
    """The NLP's objective at its answer is the exact trace given the active samples."""
    from pipeline.core.gp import SEKernel, posterior_trace
    from pipeline.core.geometry import Circle, Domain
    from pipeline.planning.bspline import evaluate_spline
    from pipeline.planning.spline_nlp import SplineNLP, SplineShape

    shape = SplineShape(n_control=5, degree=3, n_samples=8, n_obs=20, n_length=100, n_test=6,
                        n_circles=1, polygons=(), length_form="energy")
    nlp = SplineNLP(shape, max_iter=50, tol=1e-6)
    rng = np.random.default_rng(3)
    t = rng.uniform(0, 2, (6, 2))
    k = SEKernel(0.4, 2.0, 0.1)
    for n_active in (3, 5, 8):
        sol = nlp.solve(np.array([0.1, 0.1]), np.array([1.9, 0.3]), 2.6, k, t,
                        [Circle(np.array([1.0, 1.5]), 0.2)], Domain(0, 2, 0, 2),
                        clearance=1e-3, beta=50.0, length_rtol=1e-7, n_active=n_active)
        x = evaluate_spline(sol.control_points, 3, (np.arange(n_active) + 0.5) / n_active)
        assert sol.objective == pytest.approx(posterior_trace(k, x, t), rel=1e-9)


def _random_nlp_point(nlp, rng):
    """Random interior control points z and a parameter vector with real obstacles."""
    from pipeline.planning.spline_nlp import pack_obstacles

    sh = nlp.shape
    z = rng.uniform(0.2, 1.8, 2 * (sh.n_control - 2))
    obstacles = [Circle(np.array([1.0, 1.5]), 0.2), _square(0.3, 0.9, 0.3),
                 Polygon(np.array([[1.2, 0.2], [1.6, 0.25], [1.75, 0.6], [1.4, 0.8], [1.1, 0.5]]))]
    circ, polys = pack_obstacles(obstacles, sh.n_circles, sh.polygons)
    w, b = nlp.objective_parameters(sh.n_samples - 1)
    p = [[0.1, 0.1], [1.9, 0.3], [0.4, 2.0, 0.1], [50.0, 400.0], rng.uniform(0, 2, (sh.n_test, 2)).reshape(-1, order="F"),
         np.sqrt(rng.uniform(0.2, 2.0, sh.n_test)),              # square roots of the test weights
         w, b.reshape(-1, order="F"), circ.reshape(-1, order="F")] + [a.reshape(-1, order="F") for a in polys]
    return z, np.concatenate([np.ravel(a) for a in p])


@pytest.mark.parametrize("obstacle_form", ["samples", "softmin"])
def test_composed_backend_equals_scalar_graph(obstacle_form):
    """The composed NLP (cached SX pieces in an MX graph) is the same function as the SX one."""
    from pipeline.planning.spline_nlp import SplineNLP, SplineShape

    fs = {}
    for backend in ("sx", "composed"):
        shape = SplineShape(n_control=5, degree=3, n_samples=8, n_obs=20, n_length=100, n_test=6,
                            n_circles=2, polygons=((4, 2), (8, 1)), length_form="energy",
                            hessian="limited-memory", obstacle_form=obstacle_form, backend=backend)
        nlp = SplineNLP(shape, max_iter=50, tol=1e-6)
        fs[backend] = [nlp._solver.get_function(n) for n in ("nlp_f", "nlp_g", "nlp_grad_f", "nlp_jac_g")]
    rng = np.random.default_rng(0)
    for _ in range(3):
        z, p = _random_nlp_point(nlp, rng)
        for a, b in zip(fs["sx"], fs["composed"]):
            for x, y in zip(a(z, p) if a.n_out() > 1 else [a(z, p)], b(z, p) if b.n_out() > 1 else [b(z, p)]):
                np.testing.assert_allclose(np.asarray(x.full()), np.asarray(y.full()), rtol=1e-10, atol=1e-12)


def test_softmin_rows_bound_the_sample_minimum():
    """Each softmin row lies in [min_j h_j - log(n_obs) / gamma, min_j h_j]: conservative, and tight."""
    from pipeline.planning.spline_nlp import SplineNLP, SplineShape

    rows = {}
    for form in ("samples", "softmin"):
        shape = SplineShape(n_control=5, degree=3, n_samples=4, n_obs=20, n_length=100, n_test=6,
                            n_circles=2, polygons=((4, 2), (8, 1)), hessian="limited-memory",
                            obstacle_form=form)
        nlp = SplineNLP(shape, max_iter=50, tol=1e-6)
        rows[form] = nlp._solver.get_function("nlp_g")
    rng = np.random.default_rng(1)
    gamma = 400.0
    for _ in range(5):
        z, p = _random_nlp_point(nlp, rng)
        h = np.asarray(rows["samples"](z, p).full()).ravel()[1:].reshape(-1, 20)   # (obstacle slots, n_obs)
        soft = np.asarray(rows["softmin"](z, p).full()).ravel()[1:]
        assert np.all(soft <= h.min(axis=1) + 1e-12)
        assert np.all(soft >= h.min(axis=1) - np.log(20) / gamma - 1e-12)


@given(st.floats(-2, 2), st.floats(-2, 2), st.floats(0, 2 * np.pi), st.floats(0, 3), st.floats(1.0, 3.0))
@settings(max_examples=50, deadline=None)
def test_ellipse_bounds_contain_and_touch_the_ellipse(cx, cy, phi, dist, ratio):
    from pipeline.planning.refinement import ellipse_bounds

    u = np.array([cx, cy])
    v = u + dist * np.array([np.cos(phi), np.sin(phi)])
    budget = max(dist * ratio, 1e-3)
    a = budget / 2
    b = np.sqrt(max(a * a - dist * dist / 4, 0.0))
    t = np.linspace(0, 2 * np.pi, 4001)
    local = np.stack([a * np.cos(t), b * np.sin(t)], axis=1)
    rot = np.array([[np.cos(phi), -np.sin(phi)], [np.sin(phi), np.cos(phi)]])
    pts = (u + v) / 2 + local @ rot.T
    x0, y0, x1, y1 = ellipse_bounds(u, v, budget)
    tol = 1e-9 * max(1.0, budget)
    assert pts[:, 0].min() >= x0 - tol and pts[:, 0].max() <= x1 + tol
    assert pts[:, 1].min() >= y0 - tol and pts[:, 1].max() <= y1 + tol
    # tight: sampled extremes reach the box to within the sampling resolution
    assert max(x1 - pts[:, 0].max(), pts[:, 0].min() - x0, y1 - pts[:, 1].max(), pts[:, 1].min() - y0) <= 1e-5 * budget


# --------------------------------------------------------------------------- redistribution to straight segments

def _corridor_segments(measurement_spacing):
    """A three-edge corridor whose segments are all straight with no slack (the
    allocation's degenerate answer when every test point is already within reach),
    with a third of the budget unused; ``(scenario, segs, u, v, n_s)``."""
    from pipeline.core.scenario import scenario_from_dict
    from pipeline.planning.refinement import straight_segment

    d = {"name": "corridor", "domain": {"xmin": 0.0, "xmax": 4.0, "ymin": 0.0, "ymax": 2.0}, "obstacles": [],
         "graph": {"vertices": [[0.5, 1.0], [1.5, 1.0], [2.5, 1.0], [3.5, 1.0]], "edges": [[0, 1], [1, 2], [2, 3]]},
         "kernel": {"lengthscale": 0.3, "variance": 1.0, "noise_variance": 0.1},
         "test_points": [[0.9, 1.4], [2.0, 0.6], [3.1, 1.4]],
         "start": [0.5, 1.0], "goal": [3.5, 1.0], "budget": 4.5}
    d.update({"measurement_spacing": measurement_spacing} if measurement_spacing else {"n_measurements": 20})
    s = scenario_from_dict(d)
    u = s.graph.vertices[:3].copy()
    v = s.graph.vertices[1:].copy()
    segs = [straight_segment(i, u[i], v[i], 1.0, "no_slack") for i in range(3)]
    return s, segs, u, v, np.full(3, 6)


@pytest.mark.parametrize("mode,spacing,receives", [
    ("underway", 0.1, True), ("underway", None, False), ("never", 0.1, False), ("always", None, True)])
def test_redistribution_to_straight_segments(mode, spacing, receives):
    """With underway sampling a longer route takes more measurements, so the unused budget
    also goes to segments the allocation left straight; with a fixed count (or "never")
    they stay straight."""
    from pipeline.planning.refinement import assemble, redistribute, route_objective, straight_receives

    s, segs, u, v, n_s = _corridor_segments(spacing)
    rcfg = _params(redistribute_straight=mode).refinement
    assert straight_receives(s, rcfg) is receives
    log = []
    out = redistribute(s, rcfg, segs, u, v, n_s, log)
    j0 = route_objective(s, assemble(segs, s))
    if not receives:
        assert log == [] and out == segs
        return
    assert log and log[0]["moves"] and log[0]["accepted"]
    assert any(x.refined for x in out)
    length = sum(x.length for x in out)
    assert 3.0 < length <= s.budget * (1 + 1e-7)
    assert route_objective(s, assemble(out, s)) < j0


def test_safeguard_search_stops_on_its_node_limit_and_records_it():
    """The safeguard's full-budget graph search is cut by a node count (the same route on any
    machine), with the wall clock only a safety net; a limit it does not reach changes nothing."""
    from pipeline.planning.graph_stage import plan_graph
    from pipeline.planning.refinement import best_of_graph, graph_route
    from pipeline.core.routes import PlanResult
    from pipeline.experiments.scaling import scaled_instance

    scenario = scaled_instance(0, n_vertices=11, n_obstacles=12, n_test_points=35, n_measurements=60)
    p = PlannerParams()      # its full-budget search: 87 nodes
    straight = PlanResult(path=np.vstack([scenario.start, scenario.goal]), status="refined", stages={})
    cut = best_of_graph(scenario, p.with_overrides({"refinement": {"graph_safeguard_node_limit": 5}}), straight)
    search = cut.stages["selected"]["search"]
    assert search["status"] == "node_limit" and search["explored"] == 5 and search["gap"] > 0
    full = best_of_graph(scenario, p, straight)
    assert full.stages["selected"]["search"]["status"] == "optimal"
    assert full.stages["selected"]["search"]["explored"] < p.refinement.graph_safeguard_node_limit
    exact = plan_graph(scenario, p.with_overrides({"graph": {"budget_fraction": 1.0}}))
    np.testing.assert_allclose(graph_route(scenario, exact.stages["graph"]["path_vertices"]), full.path)
    assert cut.stages["selected"]["objective_graph"] >= full.stages["selected"]["objective_graph"] - 1e-12


def test_a_curve_a_rounding_error_beyond_the_domain_edge_is_inside_it():
    """Control points on the domain's edge (IPOPT's bounds) give curve points about 1e-16 beyond
    it; the refinement and the polish accept them as the verifier does (a strict test rejected a
    polish at budget 60 on the synthetic map), and still reject a real excursion."""
    from pipeline.core.scenario import inside_domain

    sc = Scenario(name="edge", domain=Domain(0.0, 3.5, 0.0, 3.5), obstacles=(), kernel=SEKernel(0.35, 10.0, 0.1),
                  test_points=np.array([[1.0, 1.0]]), start=np.array([0.5, 0.5]), goal=np.array([3.0, 0.5]),
                  budget=10.0, n_measurements=10)
    edge = np.nextafter(3.5, 4.0)                 # 3.5 + 4.4e-16
    assert edge > 3.5 and not sc.domain.contains(np.array([[edge, 1.0]]))[0]
    assert inside_domain(sc, np.array([[0.5, 0.5], [edge, 1.0], [3.0, np.nextafter(0.0, -1.0)]]))
    assert not inside_domain(sc, np.array([[0.5, 0.5], [3.5 + 1e-6, 1.0]]))
    assert not inside_domain(sc, np.array([[0.5, 0.5], [1.0, -1e-6]]))


def test_a_rejected_redistribution_round_is_retried_smaller_with_backtracking(monkeypatch):
    """With ``redistribute_backtrack`` a round that raises J does not end the redistribution:
    the next round offers that fraction of what the rejected one offered, and its route is kept
    when J drops; without it the first rejection ends the redistribution."""
    import pipeline.planning.refinement as ref

    s, segs, u, v, n_s = _corridor_segments(0.1)
    unused = ref.usable_budget(s) - sum(x.length for x in segs)
    j_base = ref.route_objective(s, ref.assemble(segs, s))
    grown = lambda path: polyline_length(path) - sum(x.length for x in segs)  # noqa: E731

    def objective(sc, path):
        """J of a route: the start's, lower when it grew by at most 0.6 of the unused budget,
        higher beyond."""
        g = grown(path)
        return j_base if g <= 1e-9 else (j_base - 1.0 if g <= 0.6 * unused else j_base + 1.0)

    monkeypatch.setattr(ref, "route_objective", objective)
    for backtrack, offered, accepted in [(0.0, [1.0], [False]), (0.5, [1.0, 0.5], [False, True])]:
        rcfg = _params(redistribute_straight="always", redistribute_rounds=2,
                       redistribute_backtrack=backtrack).refinement
        log = []
        out = ref.redistribute(s, rcfg, segs, u, v, n_s, log)
        assert [r["accepted"] for r in log] == accepted
        np.testing.assert_allclose([r["offered"] / unused for r in log], offered, rtol=1e-9)
        assert all(r["unused_before"] == pytest.approx(unused) for r in log)
        assert (out is segs) == (not any(accepted))
        if any(accepted):
            assert 0 < grown(ref.assemble(out, s)) <= 0.6 * unused + 1e-9


def test_a_resolve_after_a_retry_starts_at_the_finer_obstacle_check_warm(monkeypatch):
    """A segment whose coarse attempt failed was solved at the finer obstacle check; its re-solve
    (``fine_first``, as redistribution and the coupled sweeps pass it) starts there, warm-started
    from that solve, and records the retry again for the next re-solve."""
    import dataclasses

    from pipeline.planning import spline_nlp

    real, seen = spline_nlp.SplineNLP.solve, []

    def coarse_fails(self, *args, **kwargs):
        seen.append((self.shape.n_obs, kwargs.get("warm_start") is not None))
        sol = real(self, *args, **kwargs)
        return dataclasses.replace(sol, success=False, status="Restoration_Failed") if self.shape.n_obs == 40 else sol

    monkeypatch.setattr(spline_nlp.SplineNLP, "solve", coarse_fails)
    sc, cfg = small_scenario(), _params().refinement
    u, v = sc.graph.vertices[0], sc.graph.vertices[1]
    budget = 1.3 * float(np.linalg.norm(v - u))
    first = refine_segment(0, u, v, budget, sc, 8, cfg)
    assert first.refined and first.retries == ("finer_obstacle_check",) and seen == [(40, False), (80, False)]
    seen.clear()
    again = refine_segment(0, u, v, 1.05 * budget, sc, 8, cfg, init_control_points=first.control_points,
                           warm_start=first.warm, fine_first=True)
    assert again.refined and again.retries == ("finer_obstacle_check",) and seen == [(80, True)]
    seen.clear()
    refine_segment(0, u, v, 1.05 * budget, sc, 8, cfg, init_control_points=first.control_points,
                   warm_start=first.warm)
    assert seen[0] == (40, False)


@pytest.mark.parametrize("cold", [False, True])
def test_redistribution_resolves_skip_the_cold_retry_unless_asked(monkeypatch, cold):
    """A redistribution re-solve of a curved segment gets the refinement's retries without the
    cold shorter-bound one (``redistribute_cold_retries`` false: a failed re-solve keeps its
    curve), and starts at the finer check when the segment's last solve needed a retry other than a
    rescaled bound."""
    import pipeline.planning.refinement as ref

    real, warm_tasks = ref._run_segments, []

    def capture(tasks, n_jobs, time_limit_s=None):
        warm_tasks.extend(t for t in tasks if len(t) > 11)      # a curved segment's re-solve
        return real(tasks, n_jobs, time_limit_s)

    monkeypatch.setattr(ref, "_run_segments", capture)
    params = _params(redistribute_cold_retries=cold, redistribute_rounds=1)
    first = ref.refine_segments(small_scenario(), _params(redistribute_rounds=0), [0, 1, 2, 3])
    ref.refine_segments(small_scenario(), params, [0, 1, 2, 3])
    assert warm_tasks and all(t[6].shorter_retry == (1 if cold else 0) for t in warm_tasks)
    retried = {s.index: s.needed_finer_check for s in first.segments}
    assert all(t[12] == retried[t[0]] for t in warm_tasks)


@pytest.mark.parametrize("rescales", [0, 1])
def test_an_over_length_attempt_is_retried_from_its_own_solution_with_a_rescaled_bound(monkeypatch, rescales):
    """A raised NLP bound (a redistribution re-solve's) that the curve over-uses: with
    ``rescale_retries`` the next attempt starts from that solution with the bound times
    (budget / length)^2 and its route fits the budget; the retry does not count as a finer-check
    retry for the next re-solve. Without it the finer obstacle check, at the same bound, comes next."""
    from pipeline.planning import spline_nlp

    real, bounds = spline_nlp.SplineNLP.solve, []

    def spy(self, u, v, budget, *args, **kwargs):
        sol = real(self, u, v, budget, *args, **kwargs)
        poly = self.dense_polyline(sol.control_points)
        bounds.append((budget, polyline_length(poly), kwargs.get("init_control_points")))
        return sol

    monkeypatch.setattr(spline_nlp.SplineNLP, "solve", spy)
    sc = small_scenario()
    u, v = sc.graph.vertices[0], sc.graph.vertices[1]
    budget = 1.3 * float(np.linalg.norm(v - u))
    out = refine_segment(0, u, v, budget, sc, 8, _params(rescale_retries=rescales).refinement,
                         nlp_budget=1.25 * budget)
    first_bound, first_length, _ = bounds[0]
    assert first_bound == pytest.approx(1.25 * budget) and first_length > budget
    assert out.refined and out.length <= budget
    if rescales:
        assert out.retries == ("rescaled_bound",) and not out.needed_finer_check and len(bounds) == 2
        assert bounds[1][0] == pytest.approx(first_bound * (budget / first_length) ** 2)
        assert bounds[1][2] is not None            # from the over-long solution
    else:
        assert out.retries[0] == "finer_obstacle_check" and out.needed_finer_check
        assert bounds[1][0] == pytest.approx(first_bound)


def test_round_shares_hand_a_too_small_share_to_the_others():
    """Shares follow the weights; a segment whose share would be below min_share of its length
    gets none and the rest share its part, so the round hands out all it offers."""
    from types import SimpleNamespace

    from pipeline.planning.refinement import round_shares

    recv = [SimpleNamespace(index=i, budget=b, length=1.0, refined=True) for i, b in enumerate([1.0, 1.0, 2.0, 4.0])]
    share, skipped = round_shares(recv, 0.16, 0.0)
    np.testing.assert_allclose(share, [0.02, 0.02, 0.04, 0.08])
    assert skipped == []
    share, skipped = round_shares(recv, 0.16, 0.025)
    assert skipped == [0, 1]
    np.testing.assert_allclose(share, [0.0, 0.0, 0.16 / 3, 0.32 / 3])
    share, skipped = round_shares(recv, 0.16, 0.03, w=np.array([0.0, 1.0, 1.0, 2.0]))
    assert skipped == [0] and share.sum() == pytest.approx(0.16)
    share, skipped = round_shares(recv, 0.01, 0.5)
    assert skipped == [0, 1, 2, 3] and not share.any()
    share, skipped = round_shares(recv, 0.16, 0.0, w=np.array([0.0, 0.0, 1.0, 1.0]))
    assert skipped == [0, 1] and np.all(np.isfinite(share)) and share.sum() == pytest.approx(0.16)
    share, skipped = round_shares(recv, 0.16, 0.0, w=np.zeros(4))
    assert skipped == [0, 1, 2, 3] and not share.any()
    # a straight segment (underway: its share buys measurements) keeps even a small share
    mixed = recv[:2] + [SimpleNamespace(index=9, budget=1.0, length=1.0, refined=False)]
    share, skipped = round_shares(mixed, 0.03, 0.5)
    assert skipped == [0, 1] and share == pytest.approx([0.0, 0.0, 0.03])


def test_slack_length_bounds_get_no_share_and_multipliers_weight_the_rest():
    """A curved segment whose length multiplier is at most tol of the largest has a slack bound
    (no share); "multiplier" weights are allocation x multiplier, a straight segment taking the
    median multiplier and a negative one counting 0."""
    import dataclasses

    from pipeline.planning.refinement import straight_segment, share_weights, slack_bound_segments

    def seg(i, budget, lam):
        s = straight_segment(i, np.zeros(2), np.array([1.0, 0.0]), budget, None)
        if lam is None:
            return dataclasses.replace(s, reason="no_slack")
        return dataclasses.replace(s, refined=True, warm=((), None, None, np.array([lam, 0.0, 0.0])))

    segs = [seg(0, 1.0, 10.0), seg(1, 2.0, 4.0), seg(2, 1.0, 1e-6), seg(3, 1.0, None), seg(4, 1.0, -1e-7)]
    assert slack_bound_segments(segs, None) == set()
    assert slack_bound_segments(segs, 0.1) == {2, 4}
    assert slack_bound_segments(segs, 0.5) == {1, 2, 4}
    np.testing.assert_allclose(share_weights(segs, "allocation"), [1.0, 2.0, 1.0, 1.0, 1.0])
    np.testing.assert_allclose(share_weights(segs, "multiplier"),
                               [10.0, 8.0, 1e-6, np.median([10.0, 4.0, 1e-6, 0.0]), 0.0])


def test_redistribution_skips_slack_and_small_shares_and_records_them():
    """With the slack-bound and min-share rules a round re-solves only the segments it gives a
    share to, records the others (``inactive``, ``skipped``), and the route stays within B."""
    from pipeline.planning.refinement import refine_segments

    sc = small_scenario(extra_budget=1.2)
    params = _params(redistribute_inactive_tol=0.1, redistribute_min_share=0.01, redistribute_weights="multiplier",
                     rescale_retries=1)
    out = refine_segments(sc, params, [0, 1, 2, 3])
    assert out.redistribution
    for rnd in out.redistribution:
        moved = {m["segment"] for m in rnd["moves"]}
        assert not moved & set(rnd["inactive"]) and not moved & set(rnd["skipped"])
    assert sum(s.length for s in out.segments) <= sc.budget * (1 + 1e-7)
