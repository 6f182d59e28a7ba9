"""Every planner honours the scenario's test weights (objective sum_j w_j var_post(t_j))."""
import dataclasses

import numpy as np
import pytest

from pipeline.core.gp import posterior_trace
from pipeline.planning.allocation import allocate_budget
from pipeline.planning.bspline import basis_matrix, midpoint_parameters
from pipeline.planning.params import PlannerParams
from pipeline.planning.registry import plan
from pipeline.planning.spline_nlp import SplineShape, SplineNLP


def test_nlp_objective_is_the_weighted_trace(scenario):
    k = scenario.kernel
    tp = np.array([[1.0, 1.0], [3.0, 3.0], [1.0, 3.0]])
    w = np.array([0.2, 5.0, 1.0])
    for backend in ("sx", "mx", "composed"):
        shape = SplineShape(n_control=5, degree=3, n_samples=8, n_obs=10, n_length=50, n_test=3, n_circles=0,
                            polygons=(), hessian="limited-memory", length_form="energy", backend=backend)
        nlp = SplineNLP(shape, max_iter=30, tol=1e-6)
        sol = nlp.solve([0.5, 0.5], [3.5, 3.5], 6.0, k, tp, [], scenario.domain, clearance=0.0, beta=1.0,
                        length_rtol=1e-7, n_active=6, test_weights=w)
        x = basis_matrix(5, 3, midpoint_parameters(6)) @ sol.control_points
        assert sol.objective == pytest.approx(posterior_trace(k, x, tp, w), rel=1e-8), backend


def test_allocation_follows_the_weights():
    u = np.array([[0.0, 0.0], [2.0, 0.0]])
    v = np.array([[2.0, 0.0], [4.0, 0.0]])
    tests = np.array([[1.0, 1.2], [3.0, 1.2]])
    left = allocate_budget(u, v, tests, 5.0, 0.3, alpha=10.0, max_iter=300, test_weights=[10.0, 1.0])
    right = allocate_budget(u, v, tests, 5.0, 0.3, alpha=10.0, max_iter=300, test_weights=[1.0, 10.0])
    assert left.lengths[0] > left.lengths[1] and right.lengths[1] > right.lengths[0]


@pytest.mark.parametrize("method", ["hierarchical", "hierarchical_polish", "cmaes"])
def test_routes_go_where_the_weight_is(scenario, method):
    """Weight on one test point only: the route passes closer to it than with the weight elsewhere."""
    params = PlannerParams().with_overrides({"cmaes": {"max_iter": 60}})
    dist = {}
    for heavy in (1, 2):             # test points (3, 3) and (1, 3)
        w = np.full(len(scenario.test_points), 1e-3)
        w[heavy] = 10.0
        sc = dataclasses.replace(scenario, test_weights=w)
        r = plan(sc, method, params)
        assert r["feasible"], r["verification"]["violations"]
        p = np.asarray(r["measurements"])
        dist[heavy] = [float(np.min(np.linalg.norm(p - scenario.test_points[j], axis=1))) for j in (1, 2)]
    # weight on point 1 brings the route nearer point 1 than weight on point 2 does, and vice versa
    assert dist[1][0] < dist[2][0] and dist[2][1] < dist[1][1]
