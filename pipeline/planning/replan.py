"""Replanning at sea: receding-horizon informative planning as measurements come in (pure).

The cruise is simulated leg by leg along the plan in force. A leg executes the
next ``stations_per_leg`` stations (measurement points) of the plan; their
simulated values (``measure(points) -> values``) join the GP data; then the
rest of the route is replanned from the ship's position (the leg's last
station) to the goal with the budget left, the test points unchanged.

Objective given past measurements. The replanned route is scored by the
posterior trace at the test points given the *past and future* measurements,
``Tr Sigma_T | (X_past u X_future)`` (:func:`conditioned_trace`), the core
evaluator's trace with the past stations prepended; the core evaluator is not
changed. Planning uses it as follows:

* graph stage: the exact branch-and-bound runs with the *posterior kernel*
  given the past stations (:class:`PosteriorKernel`,
  ``k_P(a, b) = k(a, b) - k(a, P) (K_PP + s_eps^2 I)^-1 k(P, b)``), so its
  trace of a vertex set is exactly the trace given past + those vertices;
* allocation and spline refinement keep the stationary kernel (their CasADi
  NLPs are built for the SE kernel; as in the paper each segment is scored
  without conditioning on anything else), so they are not conditioned;
* a second refinement of the same graph path ("focus") scores only the test
  points the past left uncertain (posterior variance above half the prior), a
  heuristic that steers the unconditioned refinement away from what is known;
* the plan kept is the best, by the conditioned objective, of: the refined
  replanned route, the focus route, the graph-only replanned route, and the rest
  of the plan in force (always feasible). A replan can therefore never score
  worse than sailing on.

The ship's position is generally not a roadmap vertex: it joins the roadmap as
a new vertex with straight collision-free edges to every vertex within
``connect_max_length`` (:func:`augment_graph`).
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import cho_factor, cho_solve

from ..core import interrupts
from ..core.errors import PipelineError
from ..core.evaluation import arc_length_samples, polyline_length
from ..core.geometry import segments_collide
from ..core.gp import SEKernel, fit_hyperparameters, posterior_trace
from ..core.graph import Graph
from ..core.routes import PlanResult, finish_route
from ..core.scenario import Scenario
from .params import PlannerParams

__all__ = ["ReplanError", "PosteriorKernel", "conditioned_trace", "augment_graph", "cut_polyline",
           "ReplanLeg", "ReplanResult", "replan_cruise"]


class ReplanError(PipelineError, ValueError):
    """Replanning cannot run (bad leg size, a position off the roadmap, a failed first plan)."""


class PosteriorKernel:
    """The GP posterior covariance given noisy measurements at ``past`` (p, 2), as a kernel.

    ``k_P(a, b) = k(a, b) - k(a, P) (K_PP + s_eps^2 I)^-1 k(P, b)``. Callable like
    :class:`~pipeline.core.gp.SEKernel` (``(n, 2), (m, 2) -> (n, m)``), with the base
    kernel's ``noise_variance``, ``variance`` and ``lengthscale``; the trace of the
    posterior at ``T`` under ``k_P`` given ``X`` equals the trace under ``k`` given
    ``P u X``.
    """

    def __init__(self, base: SEKernel, past: np.ndarray):
        self.base = base
        self.past = np.asarray(past, float).reshape(-1, 2)
        self.noise_variance = base.noise_variance
        self.variance = base.variance
        self.lengthscale = base.lengthscale
        if len(self.past):
            kpp = base(self.past, self.past) + base.noise_variance * np.eye(len(self.past))
            self._chol = cho_factor(kpp, lower=True)

    def __call__(self, a, b) -> np.ndarray:
        k = self.base(a, b)
        if not len(self.past):
            return k
        kap = self.base(a, self.past)
        kpb = self.base(self.past, b)
        return k - kap @ cho_solve(self._chol, kpb)


def conditioned_trace(kernel: SEKernel, past: np.ndarray, future: np.ndarray, test_points: np.ndarray,
                      weights: np.ndarray | None = None) -> float:
    """(Weighted) posterior trace at ``test_points`` given ``past`` and ``future`` measurement points."""
    x = np.vstack([np.asarray(past, float).reshape(-1, 2), np.asarray(future, float).reshape(-1, 2)])
    return posterior_trace(kernel, x, test_points, weights)


def augment_graph(graph: Graph, point: np.ndarray, obstacles, max_length: float,
                  snap_tol: float = 1e-9) -> tuple[Graph, int]:
    """``graph`` with ``point`` (2,) as a vertex joined by straight collision-free edges to
    every vertex within ``max_length``; returns ``(graph, index)``.

    A point within ``snap_tol`` of a vertex is that vertex. Raises
    :class:`ReplanError` when no vertex is visible within ``max_length``.
    """
    v = np.asarray(graph.vertices, float)
    p = np.asarray(point, float).reshape(2)
    d = np.hypot(*(v - p).T)
    if d.min() <= snap_tol:
        return graph, int(np.argmin(d))
    cand = np.flatnonzero(d <= max_length)
    if len(cand):
        free = ~segments_collide(obstacles, np.repeat(p[None], len(cand), 0), v[cand])
        cand = cand[free]
    if not len(cand):
        raise ReplanError(f"position {np.round(p, 4).tolist()} sees no roadmap vertex within "
                          f"{max_length:g} planning units; raise replan.connect_max_length")
    n = len(v)
    edges = np.vstack([np.asarray(graph.edges, int), np.column_stack([np.full(len(cand), n), cand])])
    return Graph(np.vstack([v, p]), edges), n


def cut_polyline(path: np.ndarray, s: float) -> tuple[np.ndarray, np.ndarray]:
    """Split polyline ``path`` (k, 2) at arc length ``s``: ``(head, tail)`` sharing the cut point."""
    path = np.asarray(path, float)
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    s = float(np.clip(s, 0.0, cum[-1]))
    i = int(np.searchsorted(cum, s, side="right") - 1)
    i = min(i, len(seg) - 1)
    t = (s - cum[i]) / seg[i] if seg[i] > 0 else 0.0
    q = path[i] + t * (path[i + 1] - path[i])
    head = np.vstack([path[: i + 1], q])
    tail = np.vstack([q, path[i + 1:]])
    # drop zero-length duplicates at the cut
    if np.allclose(head[-1], head[-2]) and len(head) > 2:
        head = head[:-1]
        head[-1] = q
    if len(tail) > 2 and np.allclose(tail[0], tail[1]):
        tail = tail[1:]
        tail[0] = q
    return head, tail


@dataclass
class ReplanLeg:
    index: int
    n_stations_total: int
    executed_length: float
    remaining_budget: float
    position: list
    chosen: str
    candidates: dict
    plan_runtime_s: float
    kernel: dict


@dataclass
class ReplanResult:
    initial: dict                       # the non-adaptive plan (route mapping)
    plans: list                         # every plan in force, route mappings (plans[0] = initial)
    track: np.ndarray                   # executed polyline
    stations: np.ndarray                # stations measured, in order
    values: np.ndarray                  # their simulated values
    legs: list = field(default_factory=list)
    kernels: list = field(default_factory=list)   # kernel in force after each leg
    scenarios: list = field(default_factory=list)  # the problem each plan solved (scenarios[0] = the input)


def _route_from_path(sub: Scenario, path: np.ndarray, method: str, status: str, runtime: float,
                     stages: dict | None = None) -> dict:
    return finish_route(sub, method, PlanResult(path=path, status=status, stages=stages or {}), runtime)


def _plan_sub(sub: Scenario, past: np.ndarray, method: str, params: PlannerParams) -> tuple[dict, dict]:
    """Candidate routes for ``sub`` (start = the ship): {name: route}, {name: reason} for failures."""
    from .graph_stage import graph_stage, graph_stage_details
    from .refinement import refine_graph_path
    from .registry import plan

    out, failed = {}, {}
    cond = dataclasses.replace(sub, kernel=PosteriorKernel(sub.kernel, past))
    try:
        if method in ("hierarchical", "graph"):
            t0 = time.perf_counter()
            frac = params.graph.budget_fraction if method == "hierarchical" else 1.0
            g = graph_stage(cond, params, budget_fraction=frac)
            t_graph = time.perf_counter() - t0
            vpath = np.asarray(sub.graph.vertices)[np.asarray(g.path)].copy()
            vpath[0], vpath[-1] = sub.start, sub.goal
            if method == "graph":
                out["graph"] = _route_from_path(sub, vpath, "graph", g.status, t_graph,
                                                {"graph": graph_stage_details(g)})
            else:
                res = refine_graph_path(sub, params, g.path)
                res.stages = {"graph": graph_stage_details(g), **res.stages}
                out["replanned"] = _route_from_path(sub, res.path, method, res.status,
                                                    time.perf_counter() - t0, res.stages)
                out["replanned_graph_only"] = _route_from_path(sub, vpath, "graph", g.status, t_graph)
                # the same graph path refined towards the test points the past left uncertain
                # (posterior variance above half the prior): the refinement cannot condition on
                # the past exactly, this steers it away from what is already known
                var = np.diag(cond.kernel(sub.test_points, sub.test_points))
                keep = var > 0.5 * sub.kernel.variance
                if len(past) and 0 < keep.sum() < len(keep):
                    focus = dataclasses.replace(sub, test_points=sub.test_points[keep])
                    t1 = time.perf_counter()
                    res2 = refine_graph_path(focus, params, g.path)
                    out["replanned_focus"] = _route_from_path(sub, res2.path, method, res2.status,
                                                              t_graph + time.perf_counter() - t1, res2.stages)
        else:
            out["replanned"] = plan(sub, method, params)      # not conditioned (spline baselines)
    except PipelineError as exc:
        failed["replanned"] = str(exc)
    return out, failed


def replan_cruise(scenario: Scenario, params: PlannerParams, measure, *, method: str, stations_per_leg: int,
                  connect_max_length: float, refit: bool, refit_min_points: int, seed: int,
                  progress=None) -> ReplanResult:
    """Simulate the cruise with replanning after every leg; see the module docstring.

    The keyword arguments are those of the ``replan`` params section
    (:class:`pipeline.stages.params.ReplanParams`, which holds their defaults).
    ``measure(points (n, 2)) -> (n,)`` returns the simulated (noisy) measurements.
    The first plan is ``method`` on ``scenario`` (``plans[0]``, the non-adaptive
    plan). Raises :class:`ReplanError` if that plan is infeasible.
    """
    from .registry import plan

    budget = float(scenario.budget)
    if stations_per_leg < 1:
        raise ReplanError(f"stations_per_leg must be >= 1, got {stations_per_leg}")
    if scenario.graph is None:
        raise ReplanError(f"scenario {scenario.name!r} has no roadmap ('graph'); replanning needs one")
    first = plan(scenario, method, params)
    if not first["feasible"]:
        raise ReplanError(f"the first {method} plan is infeasible ({', '.join(first['verification']['violations'])})")
    plans, current, kernel, subs = [first], first, scenario.kernel, [scenario]
    stations, values, track = np.zeros((0, 2)), np.zeros(0), [np.asarray(scenario.start, float)[None]]
    executed, legs, kernels, first_leg = 0.0, [], [], True
    leg = 0
    while True:
        interrupts.check()              # a leg's solves may have swallowed a signal
        path = np.asarray(current["path"], float)
        meas = np.asarray(current["measurements"], float)
        new = meas if first_leg else meas[1:]          # a replanned route's first station is the ship
        last = len(new) <= stations_per_leg             # the plan in force has one leg left: sail to the goal
        k = len(new) if last else stations_per_leg
        leg_st = new[:k]
        n_cur = len(meas)
        idx_last = (k - 1) if first_leg else k            # index of the leg's last station in ``meas``
        s_end = polyline_length(path) * idx_last / (n_cur - 1) if n_cur > 1 else 0.0
        head, tail = cut_polyline(path, s_end)
        if last:
            head, tail = path, path[-1:]
            s_end = polyline_length(path)
        track.append(head[1:])
        executed += polyline_length(head)
        stations = np.vstack([stations, leg_st])
        values = np.concatenate([values, np.asarray(measure(leg_st), float)])
        first_leg = False
        if refit and len(stations) >= refit_min_points:
            kernel, _ = fit_hyperparameters(stations, values, n_restarts=1, seed=seed)
        kernels.append(kernel.as_dict())
        if last:
            legs.append(ReplanLeg(leg, len(stations), executed, budget - executed, leg_st[-1].tolist(),
                                  "arrived", {}, 0.0, kernel.as_dict()))
            break
        # ---- replan from the ship's position with the budget left
        pos = head[-1]
        rem = budget - executed
        t0 = time.perf_counter()
        cands, failed = {}, {}
        try:
            graph, _ = augment_graph(scenario.graph, pos, scenario.obstacles, connect_max_length)
        except ReplanError as exc:
            graph, failed["replanned"] = None, str(exc)
        # the rest of the cruise: a fixed count keeps the stations still to take (plus the ship's
        # position); underway sampling follows the remaining length by itself
        n_sub = scenario.n_measurements if scenario.measurement_spacing is not None else len(new) - k + 1
        sub = dataclasses.replace(scenario, start=pos, budget=rem, n_measurements=n_sub, graph=graph, kernel=kernel)
        if graph is not None:
            cands, failed = _plan_sub(sub, stations, method, params)
        cands["sail_on"] = _route_from_path(sub, tail, "sail_on", "rest of the plan in force", 0.0)
        scores = {}
        for name, r in cands.items():
            if r["feasible"]:
                scores[name] = conditioned_trace(kernel, stations, np.asarray(r["measurements"])[1:],
                                                 scenario.test_points, scenario.test_weights)
        chosen = min(scores, key=scores.get)
        current = cands[chosen]
        current["objective_conditioned"] = scores[chosen]
        current["conditioned_on"] = int(len(stations))
        plans.append(current)
        subs.append(sub)
        info = {n: {"conditioned_J": scores.get(n), "feasible": bool(cands[n]["feasible"]),
                    "length": float(cands[n]["length"])} for n in cands}
        info.update({n: {"error": m} for n, m in failed.items()})
        legs.append(ReplanLeg(leg, len(stations), executed, rem, pos.tolist(), chosen, info,
                              time.perf_counter() - t0, kernel.as_dict()))
        if progress:
            progress(legs[-1])
        leg += 1
    track = np.vstack(track)
    return ReplanResult(initial=first, plans=plans, track=track, stations=stations, values=values, legs=legs,
                        kernels=kernels, scenarios=subs)
