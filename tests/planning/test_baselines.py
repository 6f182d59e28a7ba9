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
    init = straight_control_points(sc.start, sc.goal, 14) + np.array([0.3, -0.3])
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
    ctrl = straight_control_points(sc.start, sc.goal, 14)
    ctrl[1:-1] += 0.1 * np.sin(np.arange(12))[:, None]
    f, viol = cmaes_fitness(sc, basis, ctrl[1:-1].reshape(1, -1), 1e3, return_violation=True)
    j, _ = evaluate_path(sc, basis @ ctrl)
    assert viol[0] == 0.0                       # the candidate is feasible: length, domain, no obstacles
    assert np.isfinite(f[0]) and abs(f[0] - j) <= 1e-8 * j
    # an infeasible candidate (over the budget) pays penalty x its excess length on top of J
    short = dataclasses.replace(sc, budget=0.5 * float(np.sum(np.linalg.norm(np.diff(basis @ ctrl, axis=0), axis=1))))
    f2, viol2 = cmaes_fitness(short, basis, ctrl[1:-1].reshape(1, -1), 1e3, return_violation=True)
    assert viol2[0] == pytest.approx(short.budget) and f2[0] == pytest.approx(j + 1e3 * viol2[0], rel=1e-12)
