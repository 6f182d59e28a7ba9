"""Receding-horizon replanning: posterior kernel, graph augmentation, the cruise loop."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pipeline.core.evaluation import LENGTH_RTOL, polyline_length, verify_route
from pipeline.core.gp import posterior_trace
from pipeline.core.routes import PlanResult, finish_route
from pipeline.planning.graph_search import branch_and_bound
from pipeline.planning.params import PlannerParams
from pipeline.planning.replan import (PosteriorKernel, ReplanError, augment_graph, conditioned_trace,
                                      cut_polyline, replan_cruise)


def test_posterior_kernel_trace_equals_trace_given_past_and_future(scenario, rng):
    k = scenario.kernel
    past, fut, t = rng.uniform(0, 4, (5, 2)), rng.uniform(0, 4, (4, 2)), scenario.test_points
    kp = PosteriorKernel(k, past)
    c = kp(fut, fut) + k.noise_variance * np.eye(4)
    kft = kp(fut, t)
    tr = np.trace(kp(t, t)) - np.trace(kft.T @ np.linalg.solve(c, kft))
    assert tr == pytest.approx(conditioned_trace(k, past, fut, t), rel=1e-10)
    assert conditioned_trace(k, np.zeros((0, 2)), fut, t) == pytest.approx(posterior_trace(k, fut, t))


def test_graph_search_with_posterior_kernel_avoids_measured_vertices(scenario):
    # unconditioned, the best path within 8 visits 4 and 3; with 4 and 3 measured it avoids 4
    g, k, t = scenario.graph, scenario.kernel, scenario.test_points
    assert branch_and_bound(g, k, t, 0, 5, 8.0).path == [0, 4, 3, 2, 5]
    past = np.repeat(g.vertices[[4, 3]], 20, axis=0)
    cond = branch_and_bound(g, PosteriorKernel(k, past), t, 0, 5, 8.0)
    assert cond.path == [0, 1, 2, 3, 5]


def test_augment_graph_connects_visible_vertices_only(scenario):
    g2, i = augment_graph(scenario.graph, np.array([1.0, 2.0]), scenario.obstacles, 2.0)
    assert i == len(scenario.graph.vertices)
    nbrs = {int(b) for a, b in g2.edges if a == i}
    assert nbrs and 2 not in nbrs                        # (3.5, 2) is behind the square
    g3, j = augment_graph(scenario.graph, scenario.graph.vertices[2], scenario.obstacles, 2.0)
    assert j == 2 and g3 is scenario.graph
    with pytest.raises(ReplanError, match="sees no roadmap vertex within 0.1"):
        augment_graph(scenario.graph, np.array([1.0, 1.0]), scenario.obstacles, 0.1)


def test_cut_polyline():
    p = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    h, t = cut_polyline(p, 1.5)
    assert polyline_length(h) == pytest.approx(1.5) and polyline_length(t) == pytest.approx(0.5)
    assert np.allclose(h[-1], t[0]) and np.allclose(h[-1], [1.0, 0.5])
    h, t = cut_polyline(p, 1.0)
    assert polyline_length(h) == pytest.approx(1.0) and len(t) >= 2


def _replan(**kw) -> dict:
    """replan_cruise's keyword arguments: the ``replan`` params defaults, updated by ``kw``."""
    from pipeline.stages.params import ReplanParams

    d = ReplanParams().model_dump()
    return {**{k: d[k] for k in ("method", "stations_per_leg", "connect_max_length", "refit", "refit_min_points",
                                 "seed")}, **kw}


def _measure(p):
    p = np.asarray(p)
    return np.sin(p[:, 0]) * np.cos(p[:, 1])


@pytest.mark.parametrize("method", ["graph", "hierarchical"])
def test_replanned_cruise_verifies_and_stays_within_budget(scenario, method):
    params = PlannerParams()
    res = replan_cruise(scenario, params, _measure, **_replan(method=method, stations_per_leg=4, connect_max_length=3.0))
    assert len(res.stations) == scenario.n_measurements and len(res.legs) == 3
    assert len(res.plans) == 3 and all(p["feasible"] for p in res.plans)
    assert all(verify_route(s, p)["ok"] for s, p in zip(res.scenarios, res.plans))
    assert polyline_length(res.track) <= scenario.budget * (1 + LENGTH_RTOL)
    track = finish_route(scenario, "replanned", PlanResult(path=res.track, status="executed"), 0.0)
    assert track["feasible"], track["verification"]
    assert verify_route(scenario, track)["ok"]
    # every station lies on the executed track, the last at the goal
    assert np.allclose(res.stations[-1], scenario.goal) and np.allclose(res.stations[0], scenario.start)
    # each replan scores (given the past) no worse than sailing on
    for leg in res.legs[:-1]:
        c = leg.candidates
        assert c[leg.chosen]["conditioned_J"] <= c["sail_on"]["conditioned_J"] + 1e-12


def test_replanned_cruise_with_underway_sampling(scenario):
    """Underway sampling: no fixed station count; the cruise ends at the goal with one measurement
    every spacing (at least) along the executed track, and it verifies."""
    sc = dataclasses.replace(scenario, measurement_spacing=0.6)
    res = replan_cruise(sc, PlannerParams(), _measure, **_replan(method="graph", stations_per_leg=4, connect_max_length=3.0))
    assert np.allclose(res.stations[-1], sc.goal) and np.allclose(res.stations[0], sc.start)
    assert all(verify_route(s, p)["ok"] for s, p in zip(res.scenarios, res.plans))
    assert polyline_length(res.track) <= sc.budget * (1 + LENGTH_RTOL)
    # arc length of each station along the executed track: consecutive stations at least a spacing apart
    a, d = res.track[:-1], np.diff(res.track, axis=0)
    cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(d, axis=1))])
    along, last = [], 0.0
    for p in res.stations:
        t = np.clip(np.einsum("ij,ij->i", p - a, d) / np.maximum(np.einsum("ij,ij->i", d, d), 1e-300), 0, 1)
        dist = np.linalg.norm(a + t[:, None] * d - p, axis=1)
        cand = np.flatnonzero(dist < 1e-9)
        s_all = cum[cand] + t[cand] * np.linalg.norm(d[cand], axis=1)
        last = float(s_all[s_all >= last - 1e-9].min())       # the first position at or after the previous one
        along.append(last)
    assert np.diff(along).min() >= 0.6 * (1 - 1e-9)
    assert len(res.stations) <= int(polyline_length(res.track) / 0.6) + 1 and len(res.legs) >= 2


def test_replan_errors(scenario):
    with pytest.raises(ReplanError, match="stations_per_leg must be >= 1"):
        replan_cruise(scenario, PlannerParams(), _measure, **_replan(stations_per_leg=0))
    with pytest.raises(ReplanError, match="has no roadmap"):
        replan_cruise(dataclasses.replace(scenario, graph=None), PlannerParams(), _measure, **_replan())
