"""``hierarchical_coupled``: the hierarchical method with segments refined in sweeps.

Same graph stage, allocation, pruning, constraints, retries, redistribution and
fallbacks as :func:`pipeline.planning.refinement.plan_hierarchical`. Then, in up
to ``coupled.max_sweeps`` sweeps over the segments, segment ``e`` re-solves its
spline NLP with the posterior trace given its own samples *and* the current
samples of every other segment (the evaluator's arc-length measurements that
fall on them), through the posterior kernel given those fixed samples
(:func:`pipeline.planning.spline_nlp.conditioning_parameters`): the NLP keeps its
size, only the objective's data change. Segment ``e``'s length bound is its
current length plus the route's unused budget, so ``sum_e length_e <= B``
holds after every step. A step is accepted only if the dense check passes and
the evaluator's J of the whole route drops, so J never rises. Sweeps stop when
one improves J by less than ``coupled.rel_tol`` (relative).
"""
from __future__ import annotations

from functools import partial

import time

import numpy as np

from ..core.evaluation import arc_length_samples
from ..core.gp import posterior_covariance
from ..core.routes import PlanResult
from ..core.scenario import Scenario
from .graph_stage import graph_stage, graph_stage_details
from .anytime import AnytimeLog
from .refinement import (assemble, best_of_graph, graph_route, refine_segment, refine_segments, route_objective,
                         usable_budget)
from .params import PlannerParams

__all__ = ["own_and_other_samples", "coupled_sweeps", "coupled_route", "plan_hierarchical_coupled"]



def own_and_other_samples(scenario: Scenario, segs: list, e: int) -> tuple[int, np.ndarray]:
    """``(n_own, others (k, 2))``: how many of the evaluator's measurements lie on segment
    ``e`` of the current route, and the measurements on all other segments."""
    lengths = np.array([s.length for s in segs])
    cum = np.concatenate([[0.0], np.cumsum(lengths)])
    path = assemble(segs, scenario)
    meas = arc_length_samples(path, scenario.n_measurements)
    total = cum[-1]
    pos = np.linspace(0.0, total, scenario.n_measurements)
    own = (pos >= cum[e] - 1e-12) & (pos <= cum[e + 1] + 1e-12)
    return int(own.sum()), meas[~own]


def coupled_sweeps(scenario: Scenario, params: PlannerParams, segs: list, u, v, log: list,
                   anytime: AnytimeLog | None = None) -> list:
    """Coordinate sweeps of conditioned segment NLPs (see the module docstring); the route
    held after each sweep goes to ``anytime``."""
    ccfg = params.coupled
    # the refinement's own retries (measured better than none on the tuning seeds)
    rcfg = params.refinement.model_copy(update={"max_iter": ccfg.max_iter})
    j_cur = route_objective(scenario, assemble(segs, scenario))
    for sweep in range(ccfg.max_sweeps):
        j_start = j_cur
        steps = []
        for e in range(len(segs)):
            s = segs[e]
            left = max(0.0, usable_budget(scenario) - float(sum(x.length for x in segs)))
            budget = s.length + left
            n_own, others = own_and_other_samples(scenario, segs, e)
            n_own = int(np.clip(n_own, rcfg.n_min_samples, ccfg.n_max_samples))
            weights = np.diag(posterior_covariance(scenario.kernel, others, scenario.test_points)).copy()
            if scenario.test_weights is not None:
                weights = weights * scenario.test_weights
            ratio = s.nlp_budget / s.length if s.refined and s.length > 0 and np.isfinite(s.nlp_budget) else 1.0
            r = refine_segment(e, u[e], v[e], budget, scenario, n_own, rcfg,
                               init_control_points=s.control_points if s.refined else None,
                               nlp_budget=budget * ratio, bend_weights=weights, condition_points=others,
                               fine_first=bool(rcfg.resolve_fine_first and s.refined and s.needed_finer_check))
            rec = {"segment": e, "refined": bool(r.refined), "reason": r.reason}
            if r.refined:
                cand = list(segs)
                cand[e] = r
                j = route_objective(scenario, assemble(cand, scenario))
                rec["objective"] = j
                if j < j_cur:
                    segs, j_cur = cand, j
                    rec["accepted"] = True
            steps.append(rec)
        log.append({"sweep": sweep, "objective_before": j_start, "objective_after": j_cur,
                    "accepted": int(sum(x.get("accepted", False) for x in steps)), "steps": steps})
        if anytime is not None:
            if j_cur < j_start:
                anytime.record(f"coupled_{sweep}", assemble(segs, scenario))
            else:
                anytime.record_value(f"coupled_{sweep}", j_cur)
        if j_start - j_cur < ccfg.rel_tol * j_start:
            break
    return segs


def coupled_route(scenario: Scenario, params: PlannerParams, *, sweeps: bool = True,
                  anytime: AnytimeLog | None = None):
    """Graph stage, allocation, refinement and (``sweeps``) the coupled sweeps:
    ``(segs, u, v, stages)``; ``segs`` is None for a trivial path. ``anytime`` (default: a
    log started now) gets the route held at each stage boundary; ``stages["anytime"]``
    is its record."""
    anytime = AnytimeLog(scenario) if anytime is None else anytime
    t0 = time.perf_counter()
    res = graph_stage(scenario, params, budget_fraction=params.graph.budget_fraction)
    t_graph = time.perf_counter() - t0
    if len(res.path) >= 2:
        anytime.record("graph", graph_route(scenario, res.path))
    refine_params = params if not sweeps else params.with_overrides(
        {"refinement": {"redistribute_straight": params.coupled.redistribute_straight}})
    out = refine_segments(scenario, refine_params, res.path, anytime)
    if out is None:
        return None, None, None, {"graph": graph_stage_details(res), "anytime": anytime.entries}
    out.times["graph_s"] = t_graph
    log_sweeps: list = []
    if sweeps:
        t1 = time.perf_counter()
        out.segments = coupled_sweeps(scenario, params, out.segments, out.u, out.v, log_sweeps, anytime)
        out.times["coupled_s"] = time.perf_counter() - t1
    stages = {"graph": graph_stage_details(res), **out.stages(), "anytime": anytime.entries}
    if sweeps:
        stages["coupled"] = log_sweeps
    return out.segments, out.u, out.v, stages


def plan_hierarchical_coupled(scenario: Scenario, params: PlannerParams) -> PlanResult:
    """The ``hierarchical_coupled`` method (see the module docstring) with the graph-fraction
    retry on a fallback (:func:`pipeline.planning.ladder.with_fraction_retry`), on the budget
    ladder (:func:`pipeline.planning.ladder.with_budget_ladder`)."""
    from .ladder import with_budget_ladder, with_fraction_retry

    return with_budget_ladder(partial(with_fraction_retry, _plan_coupled_once), scenario, params)


def _plan_coupled_once(scenario: Scenario, params: PlannerParams) -> PlanResult:
    """The ``hierarchical_coupled`` method at one budget."""
    anytime = AnytimeLog(scenario)
    segs, u, v, stages = coupled_route(scenario, params, anytime=anytime)
    if segs is None:
        return PlanResult(path=np.vstack([scenario.start, scenario.goal]), status="trivial", stages=stages)
    n_ref = sum(s.refined for s in segs)
    status = "coupled" if n_ref == len(segs) else f"coupled_{n_ref}_of_{len(segs)}"
    return best_of_graph(scenario, params, PlanResult(path=assemble(segs, scenario), status=status, stages=stages),
                         anytime)
