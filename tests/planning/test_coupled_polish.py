"""Conditioned segment objective, retries/redistribution, coupled and polish methods."""
import casadi as ca
import numpy as np

from pipeline.core.gp import SEKernel, posterior_trace
from pipeline.planning.registry import plan
from pipeline.planning.splines import _conditioned_objective_function, basis_matrix, conditioning_parameters
from pipeline.planning.params import PlannerParams

DEFAULTS = PlannerParams()


def test_conditioned_objective_is_exact_posterior_trace(rng):
    k = SEKernel(0.35, 10.0, 0.1)
    ctrl, t, others = rng.uniform(0, 3, (5, 2)), rng.uniform(0, 3, (9, 2)), rng.uniform(0, 3, (11, 2))
    n, n_act = 8, 5
    w = np.zeros(n)
    w[:n_act] = 1
    b = np.zeros((n, 5))
    b[:n_act] = basis_matrix(5, 3, (np.arange(n_act) + 0.5) / n_act)
    f = _conditioned_objective_function(ca, 5, n, len(t), 16)
    z, p, q, c = conditioning_parameters(k, others, t, 16)
    got = float(f(ctrl, [0.35, 10.0, 0.1], t, w, b, z, p, q, c))
    assert abs(got - posterior_trace(k, np.vstack([others, b[:n_act] @ ctrl]), t)) < 1e-8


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
    assert polish["objective"] <= coupled["objective"] + 1e-9
