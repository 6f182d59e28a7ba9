"""Continuous baselines: one B-spline over the whole route, by IPOPT or CMA-ES.

Both optimise the interior control points of a clamped B-spline (default
cubic, 14 control points) from the start to the goal.

* ``direct_ipopt`` (:func:`plan_direct_ipopt`, :func:`direct_ipopt_from`): the
  :class:`pipeline.splines.SplineNLP` with endpoints start/goal, budget ``B``
  and the obstacles that may meet the start-goal ellipse ``E(s, g, B)``
  (``prune: true``; a curve of length <= B never leaves it, so no feasible
  curve is lost), one smooth-minimum constraint per obstacle
  (``obstacle_form: softmin``, as the refinement), from a straight start->goal
  initial guess even when that crosses obstacles (as in the paper). IPOPT
  stops at ``max_iter`` iterations or ``time_limit_s`` seconds, whichever
  comes first; a wall-time stop is reported in the status
  (``time_limit:...``). The objective uses
  ``n_samples`` (default: ``n_measurements``) uniform-parameter samples; the
  route is scored by the common evaluator. IPOPT's status is reported as is
  and the path is returned even when infeasible (the verifier says so).
* ``cmaes`` (:func:`plan_cmaes`): continuous IPP with CMA-ES after Hitz et al.
  (2017), non-adaptive. The fitness of a control polygon is the common
  evaluator's objective (``n_measurements`` arc-length-equispaced samples of
  the dense polyline) plus ``penalty * (length excess + sum of penetration
  depths at the dense samples + sum of distances outside the domain)``,
  evaluated for the whole population at once in numpy; penetration is
  measured into the obstacles grown by ``clearance`` (those that may meet
  ``E(s, g, B)`` when ``prune: true``). The loop stops at ``max_iter``
  iterations or after ``time_limit_s`` seconds (status ``time_limit_...``).
  The best candidate ever seen is returned; its route may be infeasible.
"""
from __future__ import annotations

import dataclasses
import time

import numpy as np

from ..core import interrupts
from ..core.evaluation import arc_length_samples_batch
from ..core.gp import posterior_trace_batch
from ..core.routes import PlanResult
from .params import PlannerParams
from ..core.geometry import Circle, Polygon
from ..core.scenario import Scenario
from .bspline import basis_matrix, straight_control_points
from .nlp_memory import check_nlp_memory
from .spline_nlp import SplineShape, get_spline_nlp, obstacle_shape

__all__ = [
    "plan_direct_ipopt",
    "direct_ipopt_from",
    "plan_cmaes",
    "cmaes_fitness",
    "penetration_depth",
    "baseline_obstacles",
]


# --------------------------------------------------------------------------- degenerate

def _same_point(a, b) -> bool:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return bool(np.linalg.norm(a - b) <= 1e-12 * max(1.0, float(np.max(np.abs(a)))))


def _stay_put(scenario: Scenario, method: str) -> PlanResult:
    """start == goal: the straight start->goal line has zero length and the spline NLP
    is not differentiable there (IPOPT: Invalid_Number_Detected); the defined answer is
    the zero-length route at the start, which always verifies."""
    p = np.asarray(scenario.start, float)
    return PlanResult(path=np.vstack([p, p]), status="start_equals_goal",
                      stages={method: {"skipped": "start == goal: zero-length route at the start"}})


# --------------------------------------------------------------------------- direct IPOPT

def direct_ipopt_from(scenario: Scenario, params: PlannerParams, init_control_points: np.ndarray) -> PlanResult:
    """Direct spline optimisation by IPOPT from ``init_control_points`` (n_control, 2).

    Rows 0 and -1 are replaced by the start and goal. Used by the method and
    by the two-panel figure (two nearby initial guesses, different local
    minima). ``stages["direct_ipopt"]`` holds the IPOPT status, iterations,
    NLP objective, build/solve times and the initial/final control points.
    """
    cfg = params.direct_ipopt
    n_control, degree = cfg.n_control, cfg.degree
    init = np.array(init_control_points, dtype=float).reshape(n_control, 2)
    init[0], init[-1] = scenario.start, scenario.goal
    n_samples = int(cfg.n_samples or scenario.n_measurements)
    kept = baseline_obstacles(scenario, cfg)
    obstacle_form = cfg.obstacle_form
    n_circ, polys = obstacle_shape(kept, pad=False)
    shape = SplineShape(
        n_control=n_control, degree=degree, n_samples=n_samples, n_obs=cfg.n_obs,
        n_length=cfg.n_length, n_test=int(len(scenario.test_points)), n_circles=n_circ,
        polygons=polys, polygon_form=cfg.polygon_form, hessian=cfg.hessian,
        length_form=cfg.length_form, backend=cfg.backend, obstacle_form=obstacle_form,
    )
    check_nlp_memory(shape, "direct_ipopt", None if cfg.max_nlp_gb is None else cfg.max_nlp_gb * 2**30)
    wall = cfg.time_limit_s
    ipopt = {"max_wall_time": float(wall)} if wall else {}
    t0 = time.perf_counter()
    nlp = get_spline_nlp(shape, cfg.max_iter, cfg.tol, ipopt)
    build = time.perf_counter() - t0
    sol = nlp.solve(
        scenario.start, scenario.goal, scenario.budget, scenario.kernel, scenario.test_points,
        kept, scenario.domain, clearance=cfg.clearance,
        beta=cfg.lse_sharpness / scenario.kernel.lengthscale,
        gamma=cfg.softmin_sharpness / scenario.kernel.lengthscale,
        length_rtol=cfg.length_rtol, init_control_points=init, test_weights=scenario.test_weights,
    )
    path = nlp.dense_polyline(sol.control_points)
    path[0], path[-1] = scenario.start, scenario.goal
    time_limit_hit = "walltime" in sol.status.lower()
    status = f"time_limit_{float(wall):g}s:{sol.status}" if time_limit_hit else sol.status
    stages = {
        "direct_ipopt": {
            "status": sol.status, "success": sol.success, "iterations": sol.iterations,
            "nlp_objective": sol.objective, "build_time_s": build, "solve_time_s": sol.solve_time_s,
            "n_samples": n_samples, "n_obstacles_kept": len(kept),
            "n_obstacles_total": len(scenario.obstacles), "obstacle_form": obstacle_form,
            "time_limit_s": wall, "time_limit_hit": time_limit_hit,
            "init_control_points": init, "control_points": sol.control_points,
        }
    }
    return PlanResult(path=path, status=status, stages=stages)


def baseline_obstacles(scenario: Scenario, cfg) -> list:
    """The obstacles a whole-route baseline must respect: with ``cfg.prune``
    only those that may meet the start-goal ellipse ``E(s, g, B)`` (a route of
    length <= B never leaves it), else all."""
    from .refinement import prune_obstacles

    obstacles = list(scenario.obstacles)
    if not cfg.prune:
        return obstacles
    return prune_obstacles(obstacles, scenario.start, scenario.goal, scenario.budget)


def plan_direct_ipopt(scenario: Scenario, params: PlannerParams) -> PlanResult:
    """The ``direct_ipopt`` method: :func:`direct_ipopt_from` the straight start->goal line."""
    cfg = params.direct_ipopt
    if _same_point(scenario.start, scenario.goal):
        return _stay_put(scenario, "direct_ipopt")
    init = straight_control_points(scenario.start, scenario.goal, cfg.n_control, cfg.degree)
    return direct_ipopt_from(scenario, params, init)


# --------------------------------------------------------------------------- CMA-ES

def penetration_depth(obstacles, p: np.ndarray, margin: float = 0.0) -> np.ndarray:
    """Summed penetration depth (...,) of points ``p`` (..., 2) into ``obstacles`` grown by ``margin``.

    Circles: ``max(0, r + margin - |p - c|)``; convex polygons:
    ``max(0, margin - max_faces(n.p - o))`` (the exact depth along the best
    face). Planning units. All polygon faces are stacked into one matrix product.
    """
    p = np.asarray(p, float)
    depth = np.zeros(p.shape[:-1])
    circles = [o for o in obstacles if isinstance(o, Circle)]
    polys = [o for o in obstacles if isinstance(o, Polygon)]
    if len(circles) + len(polys) != len(obstacles):
        raise TypeError("obstacles must be Circle or Polygon")
    if circles:
        c = np.array([o.center for o in circles])
        r = np.array([o.radius for o in circles])
        d = np.sqrt(np.sum((p[..., None, :] - c) ** 2, axis=-1))
        depth += np.maximum(0.0, r + margin - d).sum(axis=-1)
    if polys:
        normals = np.vstack([o.normals for o in polys])
        offsets = np.concatenate([o.offsets for o in polys])
        starts = np.cumsum([0] + [len(o.offsets) for o in polys[:-1]])
        f = p @ normals.T - offsets
        depth += np.maximum(0.0, margin - np.maximum.reduceat(f, starts, axis=-1)).sum(axis=-1)
    return depth


def cmaes_fitness(scenario: Scenario, basis: np.ndarray, z: np.ndarray, penalty: float,
                  clearance: float = 0.0, return_violation: bool = False):
    """Penalised fitness (b,) of interior control points ``z`` (b, 2 (n_control - 2)).

    ``basis`` (q, n_control) is the dense-polyline basis matrix; penetration is
    measured into the obstacles grown by ``clearance`` (so that chords between
    dense samples that touch an obstacle do not cut it).
    """
    z = np.atleast_2d(z)
    b = len(z)
    ctrl = np.concatenate([
        np.broadcast_to(scenario.start, (b, 1, 2)), z.reshape(b, -1, 2),
        np.broadcast_to(scenario.goal, (b, 1, 2)),
    ], axis=1)
    dense = np.einsum("qn,bnk->bqk", basis, ctrl)
    length = np.sum(np.linalg.norm(np.diff(dense, axis=1), axis=2), axis=1)
    dom = scenario.domain
    outside = (np.maximum(0, dom.xmin - dense[..., 0]) + np.maximum(0, dense[..., 0] - dom.xmax)
               + np.maximum(0, dom.ymin - dense[..., 1]) + np.maximum(0, dense[..., 1] - dom.ymax))
    viol = (np.maximum(0.0, length - scenario.budget)
            + penetration_depth(scenario.obstacles, dense, clearance).sum(axis=1) + outside.sum(axis=1))
    meas = arc_length_samples_batch(dense, scenario.n_measurements)
    f = posterior_trace_batch(scenario.kernel, meas, np.asarray(scenario.test_points, float),
                              scenario.test_weights) + penalty * viol
    return (f, viol) if return_violation else f


def plan_cmaes(scenario: Scenario, params: PlannerParams, seed_offset: int = 0) -> PlanResult:
    """The ``cmaes`` method (see the module docstring).

    Seeded with ``params.seed + seed_offset + 1`` (``cma`` treats 0 as
    "seed from the clock"); deterministic for a fixed seed. The initial mean
    is the straight start->goal line, the step size ``sigma0`` (planning
    units), the iteration budget ``max_iter``; control points are bounded to
    the domain box.
    """
    import cma

    cfg = params.cmaes
    n_control, degree = cfg.n_control, cfg.degree
    basis = basis_matrix(n_control, degree, np.linspace(0.0, 1.0, cfg.n_dense + 1))
    x0 = straight_control_points(scenario.start, scenario.goal, n_control, degree)[1:-1].reshape(-1)
    dom = scenario.domain
    lb = np.tile([dom.xmin, dom.ymin], n_control - 2)
    ub = np.tile([dom.xmax, dom.ymax], n_control - 2)
    seed = params.seed + int(seed_offset) + 1
    opts = {"seed": seed, "maxiter": cfg.max_iter, "bounds": [lb.tolist(), ub.tolist()],
            "verbose": -9, "verb_log": 0, "verb_disp": 0}
    if cfg.popsize:
        opts["popsize"] = cfg.popsize
    penalty, clearance = cfg.penalty, cfg.clearance
    full = scenario
    kept = baseline_obstacles(scenario, cfg)
    scenario = dataclasses.replace(scenario, obstacles=tuple(kept))
    wall = cfg.time_limit_s
    t0 = time.perf_counter()
    es = cma.CMAEvolutionStrategy(x0, cfg.sigma0, opts)
    n_eval, time_limit_hit = 0, False
    best_free, best_free_f = None, np.inf     # best candidate with no penalty at all
    while not es.stop():
        interrupts.check()
        if wall and time.perf_counter() - t0 > float(wall):
            time_limit_hit = True
            break
        xs = es.ask()
        f, viol = cmaes_fitness(scenario, basis, np.asarray(xs), penalty, clearance, return_violation=True)
        n_eval += len(xs)
        ok = np.flatnonzero(viol <= 0)
        if ok.size:
            i = ok[np.argmin(f[ok])]
            if f[i] < best_free_f:
                best_free, best_free_f = np.array(xs[i], float), float(f[i])
        es.tell(xs, f.tolist())
    runtime = time.perf_counter() - t0
    zbest = np.asarray(es.result.xbest if es.result.xbest is not None else x0, float)   # None: no iteration ran
    chose_free = False
    if best_free is not None and float(cmaes_fitness(scenario, basis, zbest[None], penalty, clearance,
                                                    return_violation=True)[1][0]) > 0:
        zbest, chose_free = best_free, True      # penalty left on the best: take the best penalty-free one
    ctrl = np.vstack([scenario.start, zbest.reshape(-1, 2), scenario.goal])
    path = basis @ ctrl
    path[0], path[-1] = scenario.start, scenario.goal
    fbest = float(cmaes_fitness(scenario, basis, zbest[None], penalty, clearance)[0])
    fobj = float(cmaes_fitness(scenario, basis, zbest[None], 0.0)[0])
    stop = {str(k): (v if isinstance(v, (int, float, str)) else str(v)) for k, v in es.stop().items()}
    stages = {
        "cmaes": {
            "seed": seed, "iterations": int(es.countiter), "evaluations": int(n_eval),
            "popsize": int(es.popsize), "best_fitness": fbest, "best_objective": fobj,
            "penalty_part": fbest - fobj, "best_penalty_free_used": chose_free, "stop": stop,
            "runtime_s": runtime, "control_points": ctrl,
            "n_obstacles_kept": len(kept), "n_obstacles_total": len(full.obstacles),
            "time_limit_s": wall, "time_limit_hit": time_limit_hit,
        }
    }
    reason = f"time_limit_{float(wall):g}s" if time_limit_hit else "_".join(sorted(stop))
    status = ("penalty_free" if fbest - fobj <= 0 else "penalised") + "_" + reason
    return PlanResult(path=path, status=status, stages=stages)
