"""The synthetic cluttered-environment benchmark (paper Sec. "Comparisons in
obstacle-cluttered environments").

The map (domain, twelve convex obstacles, 11-vertex / 22-edge graph, kernel,
budget) is the fixed file ``data/scenarios/synthetic_cluttered.yaml``.
Instances differ by seed: start and goal are graph vertices at least
``min_separation`` apart and ``n_test_points`` test points are uniform in
free space. Every (instance, method) pair is planned in a joblib process
pool, every route is written and verified, and one CSV row per pair records
objective, runtime, length, feasibility (the verifier's) and solver status.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..core.scenario import Scenario, points_in_free_space
from ..planning.params import PlannerParams

__all__ = ["synthetic_instance", "win_counts", "direct_panels"]


def synthetic_instance(base: Scenario, seed: int, *, n_test_points: int, min_separation: float,
                       n_measurements: int | None = None) -> Scenario:
    """Instance ``seed`` of the map ``base``: random start/goal vertices and test points.

    ``n_test_points``, ``min_separation`` and ``n_measurements`` (None: the base
    map's) come from the calling stage's params section. Start and goal are distinct graph vertices at least ``min_separation``
    apart (planning units); test points (n_test_points, 2) are uniform over
    the free space (rejection sampling). Deterministic in ``seed``.
    """
    rng = np.random.default_rng(seed)
    v = base.graph.vertices
    d = np.linalg.norm(v[:, None] - v[None], axis=2)
    pairs = np.argwhere(np.triu(d >= min_separation, 1))
    if len(pairs) == 0:
        raise ValueError(f"no pair of graph vertices is {min_separation} apart")
    i, j = pairs[rng.integers(len(pairs))]
    if rng.random() < 0.5:
        i, j = j, i
    dom = base.domain
    pts = np.empty((0, 2))
    while len(pts) < n_test_points:
        cand = rng.uniform([dom.xmin, dom.ymin], [dom.xmax, dom.ymax], size=(4 * n_test_points, 2))
        pts = np.vstack([pts, cand[points_in_free_space(base, cand, tol=0.0)]])
    return dataclasses.replace(
        base,
        name=f"{base.name}_{seed:03d}",
        start=v[i].copy(),
        goal=v[j].copy(),
        test_points=pts[:n_test_points],
        n_measurements=int(n_measurements or base.n_measurements),
        meta={**base.meta, "seed": int(seed), "start_vertex": int(i), "goal_vertex": int(j)},
    )




def win_counts(rows: list[dict], ours: str, methods: list[str]) -> dict:
    """Per-instance wins of ``ours`` (feasible and strictly lower J, or the other infeasible)."""
    by = {(r["instance"], r["method"]): r for r in rows}
    instances = sorted({r["instance"] for r in rows})
    out = {}
    for m in methods:
        if m == ours:
            continue
        wins = ties = losses = 0
        for k in instances:
            a, b = by.get((k, ours)), by.get((k, m))
            if a is None or b is None:
                continue
            if a["feasible"] and (not b["feasible"] or a["objective"] < b["objective"] - 1e-9):
                wins += 1
            elif a["feasible"] == b["feasible"] and abs(a["objective"] - b["objective"]) <= 1e-9:
                ties += 1
            else:
                losses += 1
        out[m] = {"wins": wins, "ties": ties, "losses": losses}
    return out


def direct_panels(scenario, planner: PlannerParams, n_candidates: int, seed: int, spread_m: float = 0.15):
    """The paper's two-panel experiment: direct spline optimisation from two nearby
    initial guesses, one ending well, one in a poor local minimum.

    Candidate pairs are the straight start-goal guess with its interior control
    points shifted by ``+d`` and ``-d`` (d ~ N(0, spread_m^2) per coordinate,
    seeded); the pair whose verified objectives differ most is returned as
    ``((good_route, good_init_curve), (poor_route, poor_init_curve))``.
    """
    from ..planning.baselines import direct_ipopt_from
    from ..planning.registry import plan_result_to_route
    from ..planning.bspline import evaluate_spline, straight_control_points

    cfg = planner.direct_ipopt
    n_control, degree = cfg.n_control, cfg.degree
    base = straight_control_points(scenario.start, scenario.goal, n_control, degree)
    rng = np.random.default_rng(seed)
    s = np.linspace(0.0, 1.0, 200)
    best, best_spread = None, -math.inf
    for _ in range(n_candidates):
        bump = rng.normal(scale=spread_m, size=(n_control - 2, 2))
        pair = []
        for sign in (1.0, -1.0):
            init = base.copy()
            init[1:-1] += sign * bump
            route = plan_result_to_route(
                scenario, "direct_ipopt", lambda sc, p, i=init: direct_ipopt_from(sc, p, i), planner)
            pair.append((route, evaluate_spline(init, degree, s)))
        spread = (abs(pair[0][0]["objective"] - pair[1][0]["objective"])
                  if pair[0][0]["feasible"] and pair[1][0]["feasible"] else -1.0)
        if best is None or spread > best_spread:
            best, best_spread = pair, spread
    good, poor = sorted(best, key=lambda t: t[0]["objective"])
    return good, poor
