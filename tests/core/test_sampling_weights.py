"""Underway sampling (``measurement_spacing``) and weighted test points (``test_weights``)."""
import dataclasses

import numpy as np
import pytest

from pipeline.core.evaluation import evaluate_path, polyline_length, verify_route
from pipeline.core.gp import SEKernel, posterior_trace, posterior_trace_batch
from pipeline.core.routes import PlanResult, finish_route
from pipeline.core.scenario import (ScenarioError, measurement_count, scenario_from_dict, scenario_to_dict,
                                    spacing_count)


def _spec(**extra):
    d = {"name": "s", "domain": {"xmin": 0, "xmax": 10, "ymin": 0, "ymax": 10},
         "kernel": {"lengthscale": 1.0, "variance": 1.0, "noise_variance": 0.1},
         "test_points": [[2, 2], [5, 5], [8, 3]], "start": [1, 1], "goal": [9, 1], "budget": 12.0}
    d.update(extra)
    return d


def test_spacing_count_follows_length():
    assert spacing_count(10.0, 0.25) == 41
    assert spacing_count(10.1, 0.25) == 41
    assert spacing_count(9.99, 0.25) == 40
    assert spacing_count(0.1, 1.0) == 2          # start and goal at least


def test_spacing_scenario_derives_count_and_round_trips():
    sc = scenario_from_dict(_spec(measurement_spacing=0.5))
    assert sc.n_measurements == 25                # floor(12 / 0.5) + 1 at the full budget
    again = scenario_from_dict(scenario_to_dict(sc))
    assert again.measurement_spacing == 0.5 and "n_measurements" not in scenario_to_dict(sc)
    # the planning count follows a budget change
    assert dataclasses.replace(sc, budget=6.0).n_measurements == 13


@pytest.mark.parametrize("extra, match", [
    ({}, "exactly one"),
    ({"n_measurements": 10, "measurement_spacing": 0.5}, "exactly one"),
    ({"measurement_spacing": 0.0}, "> 0"),
    ({"measurement_spacing": 1e-4}, "at most 2000"),
    ({"n_measurements": 10, "test_weights": [1.0, 2.0]}, "one weight per test point"),
    ({"n_measurements": 10, "test_weights": [1.0, -2.0, 1.0]}, "> 0"),
    ({"n_measurements": 10, "test_weights": [1.0, True, 1.0]}, "positive numbers"),
])
def test_bad_sampling_or_weights_rejected(extra, match):
    with pytest.raises(ScenarioError, match=match):
        scenario_from_dict(_spec(**extra))


def test_evaluator_and_verifier_use_the_length_count():
    sc = scenario_from_dict(_spec(measurement_spacing=0.5))
    path = np.array([[1.0, 1.0], [5.0, 4.0], [9.0, 1.0]])       # length 10
    j, meas = evaluate_path(sc, path)
    assert len(meas) == measurement_count(sc, polyline_length(path)) == 21
    route = finish_route(sc, "graph", PlanResult(path=path, status="x", stages={}), 0.0)
    assert route["feasible"], route["verification"]["violations"]
    bad = dict(route, measurements=route["measurements"][:-1])
    assert "measurements" in verify_route(sc, bad)["violations"]


def test_weighted_trace_matches_definition():
    k = SEKernel(1.0, 2.0, 0.1)
    rng = np.random.default_rng(0)
    x, t = rng.uniform(0, 5, (7, 2)), rng.uniform(0, 5, (4, 2))
    w = np.array([0.5, 1.0, 2.0, 0.25])
    kxx = k(x, x) + 0.1 * np.eye(7)
    var = np.diag(k(t, t) - k(t, x) @ np.linalg.solve(kxx, k(x, t)))
    assert posterior_trace(k, x, t, w) == pytest.approx(float(w @ var), rel=1e-10)
    assert posterior_trace(k, x, t) == pytest.approx(float(var.sum()), rel=1e-10)
    batch = posterior_trace_batch(k, np.stack([x, x[::-1]]), t, w)
    assert batch == pytest.approx([w @ var] * 2, rel=1e-10)


def test_weighted_objective_reaches_the_route():
    sc = scenario_from_dict(_spec(n_measurements=10, test_weights=[1.0, 5.0, 1.0]))
    path = np.array([[1.0, 1.0], [9.0, 1.0]])
    j, meas = evaluate_path(sc, path)
    assert j == pytest.approx(posterior_trace(sc.kernel, meas, sc.test_points, sc.test_weights))
    assert j != pytest.approx(posterior_trace(sc.kernel, meas, sc.test_points))
