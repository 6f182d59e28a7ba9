"""Continuous baselines: one B-spline over the whole route, by IPOPT or CMA-ES.

Both optimise the interior control points of a clamped B-spline (default
cubic, 14 control points) from the start to the goal. Each comes cold (the
paper's setup: from the straight start->goal line) and warm (``*_warm``: from
the graph stage's route, as the hierarchical method starts); a section of the
planner params (``direct_ipopt``, ``cmaes``, ``direct_ipopt_warm``,
``cmaes_warm``) configures each.

* ``direct_ipopt`` (:func:`plan_direct_ipopt`, :func:`direct_ipopt_from`): the
  :class:`pipeline.planning.spline_nlp.SplineNLP` with endpoints start/goal, budget ``B``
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
  evaluator's objective (the scenario's measurement count -- per candidate, from
  its own length, under underway sampling -- arc-length-equispaced samples of
  the dense polyline, weighted by the scenario's test weights) plus
  ``penalty * (length excess + sum of penetration depths at the dense samples +
  sum of distances outside the domain)``, evaluated for the whole population at
  once in numpy; penetration is measured into the obstacles grown by
  ``clearance`` (those that may meet ``E(s, g, B)`` when ``prune: true``). The
  loop stops at ``max_iter`` iterations per run, ``max_evals`` evaluations over
  all runs, or after ``time_limit_s`` seconds (status ``time_limit_...``; a
  safety net). With ``restarts`` it restarts IPOP-style. The best penalty-free
  candidate ever seen is returned when there is one, else the best candidate.
* Warm starts (``start: graph``): the graph stage's route within
  ``graph.budget_fraction * B`` (the hierarchical method's stage (i)), fitted by a
  least-squares spline (:func:`fit_control_points`), is the initial guess / mean;
  the graph route is also the method's first verified route, so the method
  returns whichever of it and the optimiser's best penalty-free result scores the
  lower J (``stages["selected"]``).

Anytime record. ``stages[name]["anytime"]`` lists ``[t_s, J, label]`` entries:
seconds since the method started and J of the best verified route so far, one
entry each time it improves: the graph route when the graph stage ends (warm
starts, ``graph``); CMA-ES per generation (``generation``, its best penalty-free
candidate); IPOPT at every ``anytime_every``-th iterate whose dense polyline
passes the verifier's rules (``iterate``, :class:`pipeline.planning.anytime.IterateTracker`),
and the final iterate (``final``). Direct IPOPT returns the best verified route it
saw, so when the final iterate fails (or an earlier iterate scores better) the best
verified iterate is returned and the status says so.
"""
from __future__ import annotations

import dataclasses
import time

import numpy as np

from ..core import interrupts
from ..core.evaluation import arc_length_samples_batch, evaluate_path
from ..core.gp import posterior_trace_batch
from ..core.routes import PlanResult
from .params import PlannerParams
from ..core.geometry import Circle, Polygon
from ..core.scenario import Scenario, measurement_count
from .bspline import basis_matrix, straight_control_points
from .nlp_memory import check_nlp_memory
from .anytime import AnytimeLog, IterateTracker, verified_objective
from .spline_nlp import SplineShape, get_spline_nlp, obstacle_shape

__all__ = [
    "plan_direct_ipopt",
    "plan_direct_ipopt_warm",
    "direct_ipopt_from",
    "plan_cmaes",
    "plan_cmaes_warm",
    "cmaes_fitness",
    "penetration_depth",
    "baseline_obstacles",
    "fit_control_points",
    "initial_control_points",
    "round_trip_loop",
]


# --------------------------------------------------------------------------- degenerate

def _same_point(a, b) -> bool:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return bool(np.linalg.norm(a - b) <= 1e-12 * max(1.0, float(np.max(np.abs(a)))))


def round_trip_loop(scenario: Scenario, n: int = 64) -> np.ndarray:
    """The cold baselines' initial route when start == goal: a circle (n + 1, 2) through
    the start, closed, with circumference half the budget (planning units) and its
    centre towards the domain's centre; halved until it lies in the domain.

    (The straight start->goal line has zero length there, and the spline NLP is
    not differentiable at a zero-length curve.) Obstacles are not avoided: the
    straight line of an ordinary cold start crosses them too."""
    dom = scenario.domain
    p = np.asarray(scenario.start, float)
    d = np.array([0.5 * (dom.xmin + dom.xmax), 0.5 * (dom.ymin + dom.ymax)]) - p
    d = d / np.linalg.norm(d) if np.linalg.norm(d) > 0 else np.array([1.0, 0.0])
    r = float(scenario.budget) / (4.0 * np.pi)
    phi = np.linspace(0.0, 2.0 * np.pi, n + 1)
    back = np.arctan2(-d[1], -d[0])                  # the start's angle seen from the centre
    for _ in range(30):
        c = p + r * d
        loop = c + r * np.column_stack([np.cos(back + phi), np.sin(back + phi)])
        if np.all(dom.contains(loop)):
            break
        r *= 0.5
    loop[0] = loop[-1] = p
    return loop


# --------------------------------------------------------------------------- warm start

def fit_control_points(polyline: np.ndarray, n_control: int, degree: int) -> np.ndarray:
    """Control points (n_control, 2) of the clamped spline nearest ``polyline`` (k, 2) in least squares.

    The polyline is sampled at 20 points per control point, equally spaced by arc
    length, and matched at the same spline parameters (chord-length
    parametrisation); the end control points are pinned to the polyline's ends.
    """
    from ..core.evaluation import arc_length_samples

    poly = np.asarray(polyline, float).reshape(-1, 2)
    q = 20 * int(n_control)
    pts = arc_length_samples(poly, q)
    a = basis_matrix(n_control, degree, np.linspace(0.0, 1.0, q))
    ctrl = np.empty((n_control, 2))
    ctrl[0], ctrl[-1] = poly[0], poly[-1]
    if n_control > 2:
        rhs = pts - np.outer(a[:, 0], ctrl[0]) - np.outer(a[:, -1], ctrl[-1])
        ctrl[1:-1] = np.linalg.lstsq(a[:, 1:-1], rhs, rcond=None)[0]
    return ctrl


def initial_control_points(scenario: Scenario, params: PlannerParams, cfg) -> tuple[np.ndarray, dict]:
    """The initial guess of a baseline configured by ``cfg`` (a ``direct_ipopt*`` or ``cmaes*``
    section): ``(control points (n_control, 2), details)``. ``start: graph`` runs the graph
    stage within ``graph.budget_fraction * B``; ``details`` then holds its route
    (``graph_path`` (k, 2)), its J and its runtime."""
    if cfg.start == "straight":
        if _same_point(scenario.start, scenario.goal):
            return fit_control_points(round_trip_loop(scenario), cfg.n_control, cfg.degree), {}
        return straight_control_points(scenario.start, scenario.goal, cfg.n_control, cfg.degree), {}
    from .graph_stage import graph_stage

    t0 = time.perf_counter()
    res = graph_stage(scenario, params, budget_fraction=params.graph.budget_fraction)
    path = scenario.graph.vertices[np.asarray(res.path)].copy()
    path[0], path[-1] = scenario.start, scenario.goal
    t_graph = time.perf_counter() - t0
    j_graph = float(evaluate_path(scenario, path)[0])
    return fit_control_points(path, cfg.n_control, cfg.degree), {
        "graph_path": path, "graph_objective": j_graph, "graph_time_s": t_graph}


def _select_warm(scenario: Scenario, result: PlanResult, name: str, warm: dict) -> PlanResult:
    """Warm start: keep ``result`` unless the verifier rejects it or the graph route it started
    from (collision-free by the scenario's graph, within the budget) scores a lower J;
    recorded in ``stages['selected']``."""
    from ..core.routes import finish_route

    if not warm:
        return result
    checked = finish_route(scenario, name, result, 0.0)
    ok, j_res = bool(checked["feasible"]), float(checked["objective"])
    pick_graph = (not ok) or warm["graph_objective"] < j_res
    result.stages["selected"] = {"route": "graph_warm_start" if pick_graph else name,
                                 "objective_optimiser": j_res, "objective_graph": warm["graph_objective"],
                                 "optimiser_result_ok": ok}
    if pick_graph:
        return PlanResult(path=warm["graph_path"], status=f"graph_warm_start:{result.status}",
                          stages=result.stages)
    return result


# --------------------------------------------------------------------------- direct IPOPT

def direct_ipopt_from(scenario: Scenario, params: PlannerParams, init_control_points: np.ndarray,
                      cfg=None, name: str = "direct_ipopt", log: AnytimeLog | None = None) -> PlanResult:
    """Direct spline optimisation by IPOPT from ``init_control_points`` (n_control, 2).

    ``cfg``: the section to read (None: ``params.direct_ipopt``); ``name``: the
    stage key. Rows 0 and -1 are replaced by the start and goal. Used by the
    methods and by the two-panel figure (two nearby initial guesses, different
    local minima). ``stages[name]`` holds the IPOPT status, iterations, NLP
    objective, build/solve times and the initial/final control points.

    Iterates (``cfg.anytime_every > 0``): every ``anytime_every``-th IPOPT iterate's dense
    polyline is checked by the verifier's rules (:class:`~pipeline.planning.anytime.IterateTracker`);
    each that lowers the best J is recorded in ``log`` (label ``iterate``; default: a log
    started now). The method returns the best verified route it saw: the final iterate, or
    the best verified earlier iterate when the final one does not verify or scores a higher
    J (status ``best_iterate_<k>:<IPOPT status>``, ``stages[name]["returned"]`` says which).
    """
    cfg = params.direct_ipopt if cfg is None else cfg
    log = AnytimeLog(scenario) if log is None else log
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
    check_nlp_memory(shape, name, None if cfg.max_nlp_gb is None else cfg.max_nlp_gb * 2**30)
    wall = cfg.time_limit_s
    ipopt = {"max_wall_time": float(wall)} if wall else {}
    track = cfg.anytime_every > 0
    t0 = time.perf_counter()
    nlp = get_spline_nlp(shape, cfg.max_iter, cfg.tol, ipopt, record_iterates=track)
    build = time.perf_counter() - t0
    tracker = IterateTracker(log, nlp.dense_polyline, cfg.anytime_every, "iterate") if track else None
    sol = nlp.solve(
        scenario.start, scenario.goal, scenario.budget, scenario.kernel, scenario.test_points,
        kept, scenario.domain, clearance=cfg.clearance,
        beta=cfg.lse_sharpness / scenario.kernel.lengthscale,
        gamma=cfg.softmin_sharpness / scenario.kernel.lengthscale,
        length_rtol=cfg.length_rtol, init_control_points=init, test_weights=scenario.test_weights,
        on_iterate=tracker,
    )
    path = nlp.dense_polyline(sol.control_points)
    path[0], path[-1] = scenario.start, scenario.goal
    time_limit_hit = "walltime" in sol.status.lower()
    status = f"time_limit_{float(wall):g}s:{sol.status}" if time_limit_hit else sol.status
    ctrl = sol.control_points
    returned = "final_iterate"
    j_final = verified_objective(scenario, path)
    if tracker is not None and tracker.best_x is not None and tracker.best_j < j_final:
        # the final iterate does not verify, or an earlier verified iterate scores better
        ctrl = tracker.best_x
        path = nlp.dense_polyline(ctrl)
        path[0], path[-1] = scenario.start, scenario.goal
        k_best = tracker.best_count - 1         # IPOPT's iteration number (0: the initial guess)
        returned = f"iterate {k_best}"
        status = f"best_iterate_{k_best}:{status}"
    elif j_final < log.best:
        log.record_value("final", j_final)
    stages = {
        name: {
            "status": sol.status, "success": sol.success, "iterations": sol.iterations,
            "max_iter": cfg.max_iter,
            "nlp_objective": sol.objective, "build_time_s": build, "solve_time_s": sol.solve_time_s,
            "n_samples": n_samples, "n_obstacles_kept": len(kept),
            "n_obstacles_total": len(scenario.obstacles), "obstacle_form": obstacle_form,
            "time_limit_s": wall, "time_limit_hit": time_limit_hit, "start": cfg.start,
            "init_control_points": init, "control_points": ctrl, "returned": returned,
            "final_iterate_verified": bool(np.isfinite(j_final)),
            "anytime_every": cfg.anytime_every,
            "iterates_checked": tracker.checked if tracker is not None else 0,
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


def _direct_ipopt(scenario: Scenario, params: PlannerParams, cfg, name: str) -> PlanResult:
    """:func:`direct_ipopt_from` the initial guess ``cfg.start`` asks for; warm: the better of
    the result and the graph route (:func:`_select_warm`); anytime record in ``stages[name]``."""
    log = AnytimeLog(scenario)
    init, warm = initial_control_points(scenario, params, cfg)
    if warm:
        log.entries.append([warm["graph_time_s"], warm["graph_objective"], "graph"])
    res = direct_ipopt_from(scenario, params, init, cfg, name, log=log)
    if warm:
        res = _select_warm(scenario, res, name, warm)
        res.stages[name]["graph_time_s"] = warm["graph_time_s"]
    res.stages[name]["anytime"] = log.entries
    return res


def plan_direct_ipopt(scenario: Scenario, params: PlannerParams) -> PlanResult:
    """The ``direct_ipopt`` method: :func:`direct_ipopt_from` the straight start->goal line."""
    return _direct_ipopt(scenario, params, params.direct_ipopt, "direct_ipopt")


def plan_direct_ipopt_warm(scenario: Scenario, params: PlannerParams) -> PlanResult:
    """The ``direct_ipopt_warm`` method: direct IPOPT (``params.direct_ipopt_warm``) from the
    graph route (also the ablation "graph stage + one NLP, no allocation")."""
    return _direct_ipopt(scenario, params, params.direct_ipopt_warm, "direct_ipopt_warm")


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


def _traces(scenario: Scenario, dense: np.ndarray, length: np.ndarray) -> np.ndarray:
    """J (b,) of the dense polylines ``dense`` (b, q, 2) of lengths ``length`` (b,): each with the
    measurement count of its own length (:func:`~pipeline.core.scenario.measurement_count`),
    candidates of one count batched together."""
    counts = np.array([measurement_count(scenario, float(L)) for L in length])
    t = np.asarray(scenario.test_points, float)
    out = np.empty(len(dense))
    for n in np.unique(counts):
        idx = np.flatnonzero(counts == n)
        meas = arc_length_samples_batch(dense[idx], int(n))
        out[idx] = posterior_trace_batch(scenario.kernel, meas, t, scenario.test_weights)
    return out


def cmaes_fitness(scenario: Scenario, basis: np.ndarray, z: np.ndarray, penalty: float,
                  clearance: float = 0.0, return_violation: bool = False):
    """Penalised fitness (b,) of interior control points ``z`` (b, 2 (n_control - 2)).

    ``basis`` (q, n_control) is the dense-polyline basis matrix; penetration is
    measured into the obstacles grown by ``clearance`` (so that chords between
    dense samples that touch an obstacle do not cut it). The objective part is the
    evaluator's J of each candidate's dense polyline (its own measurement count,
    the scenario's test weights).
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
    f = _traces(scenario, dense, length) + penalty * viol
    return (f, viol) if return_violation else f


def _cmaes(scenario: Scenario, params: PlannerParams, cfg, name: str, seed_offset: int) -> PlanResult:
    """CMA-ES configured by ``cfg`` (see the module docstring); ``name``: the stage key."""
    import cma

    t0 = time.perf_counter()
    n_control, degree = cfg.n_control, cfg.degree
    basis = basis_matrix(n_control, degree, np.linspace(0.0, 1.0, cfg.n_dense + 1))
    init, warm = initial_control_points(scenario, params, cfg)
    x0 = init[1:-1].reshape(-1)
    dom = scenario.domain
    lb = np.tile([dom.xmin, dom.ymin], n_control - 2)
    ub = np.tile([dom.xmax, dom.ymax], n_control - 2)
    x0 = np.clip(x0, lb, ub)
    sigma0 = (float(cfg.sigma0_rel) * float(np.hypot(dom.xmax - dom.xmin, dom.ymax - dom.ymin))
              if cfg.sigma0_rel is not None else float(cfg.sigma0))
    seed = params.seed + int(seed_offset) + 1
    penalty, clearance = cfg.penalty, cfg.clearance
    full = scenario
    kept = baseline_obstacles(scenario, cfg)
    scenario = dataclasses.replace(scenario, obstacles=tuple(kept))
    wall = cfg.time_limit_s
    max_evals = np.inf if cfg.max_evals is None else int(cfg.max_evals)
    n_eval, n_iter, time_limit_hit = 0, 0, False
    best_free, best_free_f = None, np.inf     # best candidate with no penalty at all
    best_any, best_any_f = None, np.inf
    anytime = [[warm["graph_time_s"], warm["graph_objective"], "graph"]] if warm else []
    best_so_far = warm["graph_objective"] if warm else np.inf
    runs, popsize = [], cfg.popsize
    for run in range(int(cfg.restarts) + 1):
        if n_eval >= max_evals or time_limit_hit:
            break
        opts = {"seed": seed + run, "maxiter": cfg.max_iter, "bounds": [lb.tolist(), ub.tolist()],
                "verbose": -9, "verb_log": 0, "verb_disp": 0}
        if popsize:
            opts["popsize"] = popsize
        if np.isfinite(max_evals):
            opts["maxfevals"] = int(max_evals - n_eval)
        es = cma.CMAEvolutionStrategy(x0, sigma0, opts)
        run_evals = 0
        while not es.stop():
            interrupts.check()
            if wall and time.perf_counter() - t0 > float(wall):
                time_limit_hit = True
                break
            xs = es.ask()
            f, viol = cmaes_fitness(scenario, basis, np.asarray(xs), penalty, clearance, return_violation=True)
            n_eval += len(xs)
            run_evals += len(xs)
            i = int(np.argmin(f))
            if f[i] < best_any_f:
                best_any, best_any_f = np.array(xs[i], float), float(f[i])
            ok = np.flatnonzero(viol <= 0)
            if ok.size:
                i = ok[np.argmin(f[ok])]
                if f[i] < best_free_f:
                    best_free, best_free_f = np.array(xs[i], float), float(f[i])
            if best_free_f < best_so_far:
                best_so_far = best_free_f
                anytime.append([time.perf_counter() - t0, best_free_f, "generation"])
            es.tell(xs, f.tolist())
        n_iter += int(es.countiter)
        runs.append({"popsize": int(es.popsize), "iterations": int(es.countiter), "evaluations": run_evals,
                     "stop": {str(k): (v if isinstance(v, (int, float, str)) else str(v))
                              for k, v in es.stop().items()}})
        popsize = 2 * int(es.popsize)          # IPOP: double the population at each restart
    runtime = time.perf_counter() - t0
    chose_free = best_free is not None
    zbest = best_free if chose_free else (best_any if best_any is not None else x0)   # None: no iteration ran
    ctrl = np.vstack([scenario.start, zbest.reshape(-1, 2), scenario.goal])
    path = basis @ ctrl
    path[0], path[-1] = scenario.start, scenario.goal
    fbest = float(cmaes_fitness(scenario, basis, zbest[None], penalty, clearance)[0])
    fobj = float(cmaes_fitness(scenario, basis, zbest[None], 0.0)[0])
    stop = runs[-1]["stop"] if runs else {}
    stages = {
        name: {
            "seed": seed, "iterations": n_iter, "evaluations": int(n_eval),
            "popsize": runs[0]["popsize"] if runs else None, "sigma0": sigma0, "start": cfg.start,
            "restarts_run": max(0, len(runs) - 1), "runs": runs, "max_evals": cfg.max_evals,
            "best_fitness": fbest, "best_objective": fobj,
            "penalty_part": fbest - fobj, "best_penalty_free_used": chose_free, "stop": stop,
            "runtime_s": runtime, "control_points": ctrl,
            "n_obstacles_kept": len(kept), "n_obstacles_total": len(full.obstacles),
            "time_limit_s": wall, "time_limit_hit": time_limit_hit, "anytime": anytime,
            **({"graph_time_s": warm["graph_time_s"]} if warm else {}),
        }
    }
    reason = f"time_limit_{float(wall):g}s" if time_limit_hit else "_".join(sorted(stop))
    status = ("penalty_free" if fbest - fobj <= 0 else "penalised") + "_" + reason
    return _select_warm(full, PlanResult(path=path, status=status, stages=stages), name, warm)


def plan_cmaes(scenario: Scenario, params: PlannerParams, seed_offset: int = 0) -> PlanResult:
    """The ``cmaes`` method (see the module docstring), configured by ``params.cmaes``.

    Seeded with ``params.seed + seed_offset + 1`` (``cma`` treats 0 as
    "seed from the clock"); deterministic for a fixed seed. The initial mean
    is the straight start->goal line, the step size ``sigma0`` (planning
    units), the iteration budget ``max_iter``; control points are bounded to
    the domain box.
    """
    return _cmaes(scenario, params, params.cmaes, "cmaes", seed_offset)


def plan_cmaes_warm(scenario: Scenario, params: PlannerParams, seed_offset: int = 0) -> PlanResult:
    """The ``cmaes_warm`` method, configured by ``params.cmaes_warm``: the initial mean is the
    graph route, the step size relative to the domain, IPOP restarts while evaluations remain."""
    return _cmaes(scenario, params, params.cmaes_warm, "cmaes_warm", seed_offset)
