"""Single-spline baselines: direct IPOPT and CMA-ES."""
import dataclasses

import numpy as np
import pytest

from pipeline.planning.baselines import cmaes_fitness, direct_ipopt_from, penetration_depth, plan_cmaes, plan_direct_ipopt
from pipeline.planning.params import PlannerParams
from pipeline.core.evaluation import evaluate_path
from pipeline.core.gp import SEKernel
from pipeline.core.routes import finish_route
from pipeline.core.geometry import Circle, Domain, Polygon
from pipeline.core.scenario import Scenario
from pipeline.planning.bspline import basis_matrix, straight_control_points

PARAMS = {
    "direct_ipopt": {
        "n_control": 14, "degree": 3, "max_iter": 300, "n_samples": None, "n_obs": 80,
        "n_length": 300, "clearance": 1e-2, "lse_sharpness": 30.0, "hessian": "limited-memory",
        "tol": 1e-6, "polygon_form": "lse", "length_form": "energy", "length_rtol": 1e-7,
        "backend": "mx",
    },
    "cmaes": {"n_control": 14, "degree": 3, "max_iter": 30, "popsize": None, "sigma0": 0.3,
              "n_dense": 300, "penalty": 1e3, "clearance": 1e-2},
}


def _params(section=None, **kw):
    p = PlannerParams().with_overrides(PARAMS)
    return p.with_overrides({section: kw}) if section else p


def scenario(obstacles=True) -> Scenario:
    obs = (Circle(np.array([1.0, 1.0]), 0.25),
           Polygon(np.array([[1.5, 0.3], [1.8, 0.3], [1.8, 0.6], [1.5, 0.6]]))) if obstacles else ()
    rng = np.random.default_rng(1)
    tests = rng.uniform(0.0, 2.0, (12, 2))
    if obstacles:
        tests = tests[np.all([o.signed_distance(tests) > 0 for o in obs], axis=0)]
    return Scenario(
        name="baseline_small", domain=Domain(0.0, 2.0, 0.0, 2.0), obstacles=obs,
        kernel=SEKernel(0.35, 10.0, 0.1), test_points=tests, start=np.array([0.1, 0.1]),
        goal=np.array([1.9, 1.9]), budget=5.0, n_measurements=20,
    )


def _check_route(sc, res, method):
    route = finish_route(sc, method, res, 0.0)
    assert len(route["path"]) >= 50
    assert route["path"][0] == list(sc.start) and route["path"][-1] == list(sc.goal)
    checks = route["verification"]
    assert "endpoints" not in checks["violations"] and "measurements" not in checks["violations"]
    return route


def test_direct_ipopt_small_iteration_run_reports_status():
    sc = scenario()
    res = plan_direct_ipopt(sc, _params("direct_ipopt", max_iter=3))
    assert res.status == "Maximum_Iterations_Exceeded"
    assert res.stages["direct_ipopt"]["iterations"] == 3
    _check_route(sc, res, "direct_ipopt")


def test_direct_ipopt_obstacle_free_is_feasible_and_improves():
    sc = scenario(obstacles=False)
    res = plan_direct_ipopt(sc, _params())
    assert res.stages["direct_ipopt"]["success"], res.status
    route = _check_route(sc, res, "direct_ipopt")
    assert route["feasible"], route["verification"]
    j_line, _ = evaluate_path(sc, np.vstack([sc.start, sc.goal]))
    assert route["objective"] < 0.9 * j_line


def test_direct_ipopt_from_custom_initial_guess():
    sc = scenario()
    p = _params()
    init = straight_control_points(sc.start, sc.goal, 14, 3) + np.array([0.3, -0.3])
    res = direct_ipopt_from(sc, p, init)
    np.testing.assert_allclose(res.stages["direct_ipopt"]["init_control_points"][1:-1], init[1:-1])
    _check_route(sc, res, "direct_ipopt")


def test_cmaes_small_run_and_determinism():
    sc = scenario()
    p = _params()
    a = plan_cmaes(sc, p)
    b = plan_cmaes(sc, p)
    c = plan_cmaes(sc, p, seed_offset=1)
    np.testing.assert_array_equal(a.path, b.path)
    assert not np.array_equal(a.path, c.path)
    assert a.stages["cmaes"]["iterations"] == 30
    route = _check_route(sc, a, "cmaes")
    st = a.stages["cmaes"]
    # the reported fitness splits into the evaluator's J and penalty x the chosen curve's violation
    cfg = p.cmaes
    assert st["n_obstacles_kept"] == len(sc.obstacles)
    basis = basis_matrix(cfg.n_control, cfg.degree, np.linspace(0, 1, cfg.n_dense + 1))
    ctrl = np.asarray(st["control_points"])
    _, viol = cmaes_fitness(sc, basis, ctrl[1:-1].reshape(1, -1), cfg.penalty, cfg.clearance, return_violation=True)
    assert st["penalty_part"] == pytest.approx(cfg.penalty * viol[0], rel=1e-9, abs=1e-9)
    assert np.isfinite(route["objective"]) and route["objective"] > 0
    # the reported objective is the common evaluator's (the fitness minus penalties)
    assert abs(route["objective"] - st["best_objective"]) <= 1e-8 * route["objective"]


def test_penetration_depth_matches_signed_distance():
    sc = scenario()
    p = np.random.default_rng(0).uniform(0, 2, (400, 2))
    ref = sum(np.maximum(0.0, -o.signed_distance(p)) for o in sc.obstacles)
    np.testing.assert_allclose(penetration_depth(sc.obstacles, p), ref, atol=1e-12)


def test_cmaes_fitness_equals_common_evaluator_when_feasible():
    sc = scenario(obstacles=False)
    basis = basis_matrix(14, 3, np.linspace(0, 1, 301))
    ctrl = straight_control_points(sc.start, sc.goal, 14, 3)
    ctrl[1:-1] += 0.1 * np.sin(np.arange(12))[:, None]
    f, viol = cmaes_fitness(sc, basis, ctrl[1:-1].reshape(1, -1), 1e3, return_violation=True)
    j, _ = evaluate_path(sc, basis @ ctrl)
    assert viol[0] == 0.0                       # the candidate is feasible: length, domain, no obstacles
    assert np.isfinite(f[0]) and abs(f[0] - j) <= 1e-8 * j
    # an infeasible candidate (over the budget) pays penalty x its excess length on top of J
    short = dataclasses.replace(sc, budget=0.5 * float(np.sum(np.linalg.norm(np.diff(basis @ ctrl, axis=0), axis=1))))
    f2, viol2 = cmaes_fitness(short, basis, ctrl[1:-1].reshape(1, -1), 1e3, return_violation=True)
    assert viol2[0] == pytest.approx(short.budget) and f2[0] == pytest.approx(j + 1e3 * viol2[0], rel=1e-12)


# --------------------------------------------------------------------------- warm starts, caps, sampling

from pipeline.planning.baselines import fit_control_points, plan_cmaes_warm, plan_direct_ipopt_warm  # noqa: E402
from pipeline.planning.graph_stage import plan_graph  # noqa: E402

WARM = {"cmaes_warm": {"n_dense": 200, "max_evals": 600, "restarts": 2, "max_iter": 20},
        "direct_ipopt_warm": {"n_obs": 60, "n_length": 200, "max_iter": 200}}


def test_fit_control_points_reproduces_a_spline_and_pins_ends():
    ctrl = straight_control_points(np.zeros(2), np.array([3.0, 1.0]), 10, 3)
    ctrl[1:-1] += 0.2 * np.cos(np.arange(8))[:, None]
    poly = basis_matrix(10, 3, np.linspace(0, 1, 2000)) @ ctrl
    fit = fit_control_points(poly, 10, 3)
    np.testing.assert_allclose(fit[[0, -1]], ctrl[[0, -1]])
    curve = basis_matrix(10, 3, np.linspace(0, 1, 400)) @ fit
    ref = basis_matrix(10, 3, np.linspace(0, 1, 400)) @ ctrl
    # the same curve up to the parametrisation: every fitted point lies near the reference curve
    d = np.min(np.linalg.norm(curve[:, None] - poly[None], axis=2), axis=1)
    assert d.max() < 0.05 and abs(np.sum(np.linalg.norm(np.diff(curve, axis=0), axis=1))
                                  - np.sum(np.linalg.norm(np.diff(ref, axis=0), axis=1))) < 0.05


def test_warm_baselines_start_from_the_graph_route_and_never_lose_to_it(scenario):
    p = PlannerParams().with_overrides(WARM)
    graph_j = finish_route(scenario, "graph", plan_graph(scenario, p.with_overrides(
        {"graph": {"budget_fraction": 1.0}})), 0.0)["objective"]
    for fn, name in ((plan_cmaes_warm, "cmaes_warm"), (plan_direct_ipopt_warm, "direct_ipopt_warm")):
        res = fn(scenario, p)
        route = finish_route(scenario, name, res, 0.0)
        st = res.stages[name]
        assert route["feasible"], (name, route["verification"])
        sel = res.stages["selected"]
        assert route["objective"] <= sel["objective_graph"] + 1e-9
        assert st["start"] == "graph" and st["graph_time_s"] >= 0
        # anytime: times and J non-decreasing / non-increasing, ending at the returned J
        t, j = np.array([e[:2] for e in st["anytime"]], float).T
        assert np.all(np.diff(t) >= 0) and np.all(np.diff(j) <= 0)
        assert j[0] == pytest.approx(sel["objective_graph"])
        assert j[-1] == pytest.approx(route["objective"], rel=1e-9)
        assert route["objective"] < graph_j * 1.5


def test_cmaes_evaluation_cap_and_restarts(scenario):
    p = PlannerParams().with_overrides({"cmaes_warm": {"n_dense": 200, "max_evals": 500, "max_iter": 10,
                                                       "restarts": 3}})
    st = plan_cmaes_warm(scenario, p).stages["cmaes_warm"]
    pops = [r["popsize"] for r in st["runs"]]
    assert st["evaluations"] <= 500 + pops[-1] and st["evaluations"] == sum(r["evaluations"] for r in st["runs"])
    assert len(pops) >= 2 and all(b == 2 * a for a, b in zip(pops, pops[1:]))     # IPOP doubling
    assert not st["time_limit_hit"]
    q = PlannerParams().with_overrides({"cmaes_warm": {"n_dense": 200, "max_evals": 100, "restarts": 3}})
    st2 = plan_cmaes_warm(scenario, q).stages["cmaes_warm"]
    assert st2["evaluations"] <= 100 + st2["runs"][-1]["popsize"] and "maxfevals" in st2["stop"]


def test_sigma0_is_relative_to_the_domain(scenario):
    p = PlannerParams().with_overrides({"cmaes_warm": {"n_dense": 100, "max_evals": 50, "sigma0_rel": 0.1}})
    st = plan_cmaes_warm(scenario, p).stages["cmaes_warm"]
    assert st["sigma0"] == pytest.approx(0.1 * np.hypot(4.0, 4.0))


def test_cmaes_fitness_honours_underway_sampling_and_test_weights():
    import dataclasses

    sc = scenario(obstacles=False)
    basis = basis_matrix(14, 3, np.linspace(0, 1, 301))
    z = []
    for amp in (0.0, 0.3, 0.6):                       # three candidates of different lengths
        ctrl = straight_control_points(sc.start, sc.goal, 14, 3)
        ctrl[1:-1] += amp * np.sin(np.arange(12))[:, None]
        z.append(ctrl)
    w = np.linspace(0.5, 2.0, len(sc.test_points))
    under = dataclasses.replace(sc, measurement_spacing=0.2, test_weights=w)
    f = cmaes_fitness(under, basis, np.array([c[1:-1].reshape(-1) for c in z]), 0.0)   # objective part
    for fi, ctrl in zip(f, z):
        j, meas = evaluate_path(under, basis @ ctrl)
        assert abs(fi - j) <= 1e-8 * j
    counts = {len(evaluate_path(under, basis @ c)[1]) for c in z}
    assert len(counts) == 3                            # the count followed each candidate's length
