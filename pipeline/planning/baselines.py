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
  stops at ``max_iter`` iterations or ``max_wall_time_s`` seconds, whichever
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
  iterations or after ``max_wall_time_s`` seconds (status ``time_limit_...``).
  The best candidate ever seen is returned; its route may be infeasible.
"""
from __future__ import annotations

import dataclasses
import time

import numpy as np

from ..core.routes import PlanResult
from ..core.geometry import Circle, Polygon
from ..core.scenario import Scenario
from .splines import SplineShape, basis_matrix, get_spline_nlp, obstacle_shape, straight_control_points

__all__ = [
    "plan_direct_ipopt",
    "direct_ipopt_from",
    "plan_cmaes",
    "cmaes_fitness",
    "penetration_depth",
    "baseline_obstacles",
]


# --------------------------------------------------------------------------- direct IPOPT

def direct_ipopt_from(scenario: Scenario, params: dict, init_control_points: np.ndarray) -> PlanResult:
    """Direct spline optimisation by IPOPT from ``init_control_points`` (n_control, 2).

    Rows 0 and -1 are replaced by the start and goal. Used by the method and
    by the two-panel figure (two nearby initial guesses, different local
    minima). ``stages["direct_ipopt"]`` holds the IPOPT status, iterations,
    NLP objective, build/solve times and the initial/final control points.
    """
    cfg = params["direct_ipopt"]
    n_control, degree = int(cfg["n_control"]), int(cfg["degree"])
    init = np.array(init_control_points, dtype=float).reshape(n_control, 2)
    init[0], init[-1] = scenario.start, scenario.goal
    n_samples = int(cfg["n_samples"] or scenario.n_measurements)
    kept = baseline_obstacles(scenario, cfg)
    obstacle_form = str(cfg.get("obstacle_form", "samples"))
    n_circ, polys = obstacle_shape(kept, pad=False)
    shape = SplineShape(
        n_control=n_control, degree=degree, n_samples=n_samples, n_obs=int(cfg["n_obs"]),
        n_length=int(cfg["n_length"]), n_test=int(len(scenario.test_points)), n_circles=n_circ,
        polygons=polys, polygon_form=str(cfg["polygon_form"]), hessian=str(cfg["hessian"]),
        length_form=str(cfg["length_form"]), backend=str(cfg["backend"]), obstacle_form=obstacle_form,
    )
    wall = cfg.get("max_wall_time_s")
    ipopt = {"max_wall_time": float(wall)} if wall else {}
    t0 = time.perf_counter()
    nlp = get_spline_nlp(shape, int(cfg["max_iter"]), float(cfg["tol"]), ipopt)
    build = time.perf_counter() - t0
    sol = nlp.solve(
        scenario.start, scenario.goal, scenario.budget, scenario.kernel, scenario.test_points,
        kept, scenario.domain, clearance=float(cfg["clearance"]),
        beta=float(cfg["lse_sharpness"]) / scenario.kernel.lengthscale,
        gamma=float(cfg.get("softmin_sharpness", 300.0)) / scenario.kernel.lengthscale,
        length_rtol=float(cfg["length_rtol"]), init_control_points=init,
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
            "max_wall_time_s": wall, "time_limit_hit": time_limit_hit,
            "init_control_points": init, "control_points": sol.control_points,
        }
    }
    return PlanResult(path=path, status=status, stages=stages)


def baseline_obstacles(scenario: Scenario, cfg: dict) -> list:
    """The obstacles a whole-route baseline must respect: with ``cfg["prune"]``
    only those that may meet the start-goal ellipse ``E(s, g, B)`` (a route of
    length <= B never leaves it), else all."""
    from .refinement import prune_obstacles

    obstacles = list(scenario.obstacles)
    if not cfg.get("prune", False):
        return obstacles
    return prune_obstacles(obstacles, scenario.start, scenario.goal, scenario.budget)


def plan_direct_ipopt(scenario: Scenario, params: dict) -> PlanResult:
    """The ``direct_ipopt`` method: :func:`direct_ipopt_from` the straight start->goal line."""
    cfg = params["direct_ipopt"]
    init = straight_control_points(scenario.start, scenario.goal, int(cfg["n_control"]), int(cfg["degree"]))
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


def _batched_trace(kernel, x: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Posterior traces (b,) at ``t`` (m, 2) for measurement sets ``x`` (b, n, 2)."""
    def k(a, c):
        d2 = (np.sum(a * a, axis=-1)[..., :, None] + np.sum(c * c, axis=-1)[..., None, :]
              - 2.0 * a @ np.swapaxes(c, -1, -2))
        return kernel.variance * np.exp(-0.5 * np.maximum(d2, 0.0) / kernel.lengthscale**2)

    kxx = k(x, x) + kernel.noise_variance * np.eye(x.shape[1])
    kxt = k(x, t[None])
    chol = np.linalg.cholesky(kxx)
    # trace reduction = sum(kxt * kxx^-1 kxt) = |L^-1 kxt|_F^2
    w = np.linalg.solve(chol, kxt)
    return len(t) * kernel.variance - np.sum(w * w, axis=(1, 2))


def _arc_samples(dense: np.ndarray, n: int) -> np.ndarray:
    """Arc-length-equispaced samples (b, n, 2) of polylines ``dense`` (b, q, 2) (as the evaluator)."""
    seg = np.linalg.norm(np.diff(dense, axis=1), axis=2)
    cum = np.concatenate([np.zeros((len(dense), 1)), np.cumsum(seg, axis=1)], axis=1)
    out = np.empty((len(dense), n, 2))
    for i in range(len(dense)):
        s = np.linspace(0.0, cum[i, -1], n)
        out[i, :, 0] = np.interp(s, cum[i], dense[i, :, 0])
        out[i, :, 1] = np.interp(s, cum[i], dense[i, :, 1])
    return out


def cmaes_fitness(scenario: Scenario, basis: np.ndarray, z: np.ndarray, penalty: float,
                  clearance: float = 0.0) -> np.ndarray:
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
    meas = _arc_samples(dense, scenario.n_measurements)
    return _batched_trace(scenario.kernel, meas, np.asarray(scenario.test_points, float)) + penalty * viol


def plan_cmaes(scenario: Scenario, params: dict, seed_offset: int = 0) -> PlanResult:
    """The ``cmaes`` method (see the module docstring).

    Seeded with ``params["seed"] + seed_offset + 1`` (``cma`` treats 0 as
    "seed from the clock"); deterministic for a fixed seed. The initial mean
    is the straight start->goal line, the step size ``sigma0`` (planning
    units), the iteration budget ``max_iter``; control points are bounded to
    the domain box.
    """
    import cma

    cfg = params["cmaes"]
    n_control, degree = int(cfg["n_control"]), int(cfg["degree"])
    basis = basis_matrix(n_control, degree, np.linspace(0.0, 1.0, int(cfg["n_dense"]) + 1))
    x0 = straight_control_points(scenario.start, scenario.goal, n_control, degree)[1:-1].reshape(-1)
    dom = scenario.domain
    lb = np.tile([dom.xmin, dom.ymin], n_control - 2)
    ub = np.tile([dom.xmax, dom.ymax], n_control - 2)
    seed = int(params["seed"]) + int(seed_offset) + 1
    opts = {"seed": seed, "maxiter": int(cfg["max_iter"]), "bounds": [lb.tolist(), ub.tolist()],
            "verbose": -9, "verb_log": 0, "verb_disp": 0}
    if cfg["popsize"]:
        opts["popsize"] = int(cfg["popsize"])
    penalty, clearance = float(cfg["penalty"]), float(cfg["clearance"])
    full = scenario
    kept = baseline_obstacles(scenario, cfg)
    scenario = dataclasses.replace(scenario, obstacles=tuple(kept))
    wall = cfg.get("max_wall_time_s")
    t0 = time.perf_counter()
    es = cma.CMAEvolutionStrategy(x0, float(cfg["sigma0"]), opts)
    n_eval, time_limit_hit = 0, False
    while not es.stop():
        if wall and time.perf_counter() - t0 > float(wall):
            time_limit_hit = True
            break
        xs = es.ask()
        f = cmaes_fitness(scenario, basis, np.asarray(xs), penalty, clearance)
        n_eval += len(xs)
        es.tell(xs, f.tolist())
    runtime = time.perf_counter() - t0
    zbest = np.asarray(es.result.xbest if es.result.xbest is not None else x0, float)   # None: no iteration ran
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
            "penalty_part": fbest - fobj, "stop": stop, "runtime_s": runtime, "control_points": ctrl,
            "n_obstacles_kept": len(kept), "n_obstacles_total": len(full.obstacles),
            "max_wall_time_s": wall, "time_limit_hit": time_limit_hit,
        }
    }
    reason = f"time_limit_{float(wall):g}s" if time_limit_hit else "_".join(sorted(stop))
    status = ("penalty_free" if fbest - fobj <= 0 else "penalised") + "_" + reason
    return PlanResult(path=path, status=status, stages=stages)
