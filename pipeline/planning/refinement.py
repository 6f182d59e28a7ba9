"""Stage (iii): per-segment B-spline refinement, and the ``hierarchical`` method.

Pipeline of :func:`plan_hierarchical`: (i) the optimal graph path
(:func:`pipeline.planning.graph_stage.graph_stage`), (ii) budgets ``L_e`` per edge
(:func:`pipeline.planning.allocation.allocate_budget`), (iii) every edge ``u -> v``
replaced by a clamped B-spline solving the :class:`pipeline.planning.spline_nlp.SplineNLP`
with budget ``L_e``, against only the obstacles that meet the ellipse
``E(u, v, L_e)`` (paper Lemma 2: a curve of length ``<= L_e`` from ``u`` to
``v`` never leaves ``E``). Segments are independent and may run in a process
pool. Where the ellipse still holds more than ``max_kept_obstacles`` obstacles (dense
clutter, or a long segment over a whole coastline), the curve is also held in the narrowest
edge-frame rectangle that meets that many (:func:`corridor_indices`), and only those are kept:
a bounded NLP whatever the obstacle count, at the price of a narrower search.

Per-segment objective and the common evaluator: the route is scored with
``n_measurements`` points equally spaced by arc length over the *whole* route,
so a segment of length ``~L_e`` carries about ``n_measurements * L_e / sum(L)``
of them. Each segment therefore optimises the posterior trace at all test
points given ``N_e = max(n_min, round(n_measurements * L_e / sum L))``
samples of its own curve (``samples: "proportional"``; rounded up to an even
count and capped at ``n_max_samples``, default 8: the cost of the trace and
its gradient grows with N^3, and on held-out synthetic seeds a cap of 8 scored
as well as 16), or a fixed ``n_samples`` (``samples: "fixed"``). Other
segments are not conditioned on here (``hierarchical_coupled`` does, see
:mod:`pipeline.planning.coupled`).

Speed (defaults): IPOPT with a limited-memory Hessian, one softmin
constraint per kept obstacle rather than one per obstacle sample, and the
``composed`` NLP of :mod:`pipeline.planning.spline_nlp`, whose objective and per-obstacle
pieces are differentiated once per process, so a new obstacle count costs
milliseconds instead of a new symbolic build.

Safety: every refined segment is re-checked on its dense output polyline
(polyline length <= ``L_e``, exact straight-piece collision test against *all*
obstacles, domain). A failed attempt (solver failure, collision between two
obstacle samples, over length) is retried (:func:`refine_segment`): with a
finer obstacle check and the clearance multiplied by ``retry_clearance_factor``,
from an initial guess bent toward the most poorly covered reachable test point,
and with a 3% shorter NLP bound. A segment whose every attempt fails falls
back to its straight graph edge, which is always feasible (an iterate
stopped by ``max_iter`` is not a failure: it is checked like a converged
one); ``stages`` lists
which segments fell back and why. Since ``sum L_e <= B`` holds exactly, the
assembled route always verifies. Afterwards :func:`redistribute` hands the
unused budget to the refined segments (re-refined warm-started, kept only if J
drops), and :func:`best_of_graph` returns the graph-only route instead if it
scores better. ``refinement.time_limit_s`` (wall clock, default
none) bounds the refinement: segments not started in time keep their straight
edges (reason ``time_limit``).
"""
from __future__ import annotations

from collections import deque
from functools import partial

import time
from dataclasses import asdict, dataclass

import numpy as np

from .allocation import AllocationResult, allocate_budget, proportional_allocation
from .anytime import AnytimeLog
from .graph_stage import graph_stage, graph_stage_details
from .params import PlannerParams, RefinementParams
from ..core.routes import PlanResult
from ..core.threads import one_thread, set_thread_env
from ..core.geometry import CONTACT_TOL, Circle, Polygon, segments_collide
from ..core.scenario import Scenario, inside_domain
from .bspline import greville_abscissae
from .spline_nlp import (SplineShape, conditioning_parameters, get_spline_nlp, obstacle_shape, padded_count,
                         sample_slots)

__all__ = [
    "BUDGET_MARGIN",
    "usable_budget",
    "SegmentResult",
    "RefinedSegments",
    "focal_sum_lower_bound",
    "ellipse_bounds",
    "prune_indices",
    "prune_obstacles",
    "edge_frame_gaps",
    "corridor_indices",
    "edge_frame_extent",
    "segment_sample_counts",
    "refine_segment",
    "refine_segments",
    "refinement_stages",
    "refine_graph_path",
    "assemble",
    "route_objective",
    "graph_route",
    "redistribute",
    "length_multiplier",
    "slack_bound_segments",
    "share_weights",
    "round_shares",
    "straight_receives",
    "best_of_graph",
    "graph_candidates",
    "straight_segment",
    "plan_hierarchical",
    "plan_hierarchical_once",
]


#: The planners' budget margin (relative). Redistribution, the coupled sweeps and the joint
#: polish hand out at most :func:`usable_budget` ``= B (1 - BUDGET_MARGIN)``, so that rounding
#: in a route's assembly never carries it past the verifier's limit ``B (1 + LENGTH_RTOL)``
#: (:data:`pipeline.core.evaluation.LENGTH_RTOL`, the one tolerance of the budget rule). A
#: margin on the planner's side, not a second tolerance: whether a route is within budget is
#: the verifier's verdict alone.
BUDGET_MARGIN = 1e-9


def usable_budget(scenario: Scenario) -> float:
    """The length (planning units) a planner may hand out: ``B (1 - BUDGET_MARGIN)``."""
    return float(scenario.budget) * (1 - BUDGET_MARGIN)


#: IPOPT statuses whose last iterate is still checked and used (the dense
#: check below decides): the iterate is a curve like any other, only not a
#: certified local optimum. Every other failure falls back to the straight edge.
USABLE_ITERATE_STATUSES = frozenset({"Maximum_Iterations_Exceeded", "Solved_To_Acceptable_Level"})


@dataclass
class SegmentResult:
    """Outcome of one segment: its dense polyline (k, 2) from ``u`` to ``v``.

    ``refined`` is False when the straight edge was used; ``reason`` then says
    why (``no_slack``, ``solver:<IPOPT status>``, ``collision``,
    ``over_length``, ``outside_domain``).
    """

    index: int
    polyline: np.ndarray
    budget: float
    length: float
    refined: bool
    reason: str | None
    status: str
    iterations: int
    solve_time_s: float
    build_time_s: float
    n_samples: int
    n_obstacles_kept: int
    n_obstacles_total: int
    nlp_objective: float
    control_points: np.ndarray | None = None
    nlp_budget: float = float("nan")
    retries: tuple = ()
    #: the warm start of a re-solve: ``(kept obstacle indices, SplineShape, lam_x, lam_g)`` of the
    #: solve that produced ``control_points`` (None for a straight edge)
    warm: tuple | None = None
    #: half-width (planning units) of the edge-frame rectangle the curve was kept in
    #: (:func:`corridor_indices`); None when the ellipse alone pruned the obstacles
    corridor: float | None = None

    @property
    def needed_finer_check(self) -> bool:
        """Whether the solve that produced this segment moved past its first attempt for a
        reason other than a rescaled length bound (so a re-solve may start at the finer check)."""
        return any(r != "rescaled_bound" for r in self.retries)

    def summary(self) -> dict:
        d = {k: v for k, v in asdict(self).items() if k not in ("polyline", "control_points", "warm")}
        d["retries"] = list(self.retries)
        d["n_points"] = int(len(self.polyline))
        return d


# --------------------------------------------------------------------------- pruning

def focal_sum_lower_bound(obstacle, u: np.ndarray, v: np.ndarray, n_boundary: int = 128) -> float:
    """A lower bound of ``min_{x in obstacle} |x - u| + |x - v|`` (planning units).

    ``f(x) = |x - u| + |x - v|`` is convex with minimum set the segment ``uv``;
    if the obstacle meets ``uv`` the minimum is ``|u - v|``. Otherwise it is
    attained on the boundary, which is sampled with spacing ``h``; since ``f`` is
    2-Lipschitz every boundary point is within ``h / 2`` of a sample, so
    ``min(samples) - h`` never exceeds the true minimum. The obstacle is
    disjoint from ``E(u, v, L)`` whenever this bound exceeds ``L``.
    """
    u = np.asarray(u, float)
    v = np.asarray(v, float)
    duv = float(np.linalg.norm(v - u))
    if isinstance(obstacle, Circle):
        c, r = np.asarray(obstacle.center, float), float(obstacle.radius)
        d = v - u
        t = np.clip(np.dot(c - u, d) / max(np.dot(d, d), 1e-300), 0.0, 1.0)
        if np.linalg.norm(u + t * d - c) <= r:
            return duv
        th = np.linspace(0.0, 2 * np.pi, n_boundary, endpoint=False)
        pts = c + r * np.stack([np.cos(th), np.sin(th)], axis=1)
        h = 2.0 * r * np.sin(np.pi / n_boundary)          # chord between samples
        gap = np.pi * r / n_boundary                        # max arc distance to a sample
        h = max(h, 2 * gap)
    elif isinstance(obstacle, Polygon):
        # exact test: does the segment uv touch the polygon (depth > -1e-12)?
        if obstacle.segments_penetrate(u[None], v[None], tol=-1e-12)[0]:
            return duv
        a = obstacle.vertices
        b = np.roll(a, -1, axis=0)
        w = np.linspace(0.0, 1.0, n_boundary)[None, :, None]
        pts = (a[:, None] * (1 - w) + b[:, None] * w).reshape(-1, 2)
        h = float(np.max(np.linalg.norm(b - a, axis=1))) / (n_boundary - 1)
    else:
        raise TypeError(f"unknown obstacle type {type(obstacle).__name__}")
    f = np.linalg.norm(pts - u, axis=1) + np.linalg.norm(pts - v, axis=1)
    return max(duv, float(f.min()) - h)


def ellipse_bounds(u: np.ndarray, v: np.ndarray, budget: float) -> tuple[float, float, float, float]:
    """Bounding box ``(xmin, ymin, xmax, ymax)`` of the ellipse ``E(u, v, budget)``.

    Foci ``u, v`` (2,), major axis ``budget`` (planning units, ``>= |u - v|``).
    """
    u = np.asarray(u, float)
    v = np.asarray(v, float)
    c = 0.5 * (u + v)
    a = 0.5 * float(budget)
    d = v - u
    duv = float(np.hypot(*d))
    b = np.sqrt(max(a * a - 0.25 * duv * duv, 0.0))
    cos, sin = (d / duv) if duv > 0 else (1.0, 0.0)
    hx = np.sqrt((a * cos) ** 2 + (b * sin) ** 2)
    hy = np.sqrt((a * sin) ** 2 + (b * cos) ** 2)
    return c[0] - hx, c[1] - hy, c[0] + hx, c[1] + hy


def prune_indices(obstacles, u: np.ndarray, v: np.ndarray, budget: float) -> list[int]:
    """Indices (in order) of the ``obstacles`` that may meet the ellipse ``E(u, v, budget)``
    (never drops one that does).

    An obstacle whose bounding box misses the ellipse's (grown by a relative
    1e-9) is dropped at once; the rest by :func:`focal_sum_lower_bound`.
    """
    x0, y0, x1, y1 = ellipse_bounds(u, v, budget)
    pad = 1e-9 * max(1.0, float(budget))
    kept = []
    for i, o in enumerate(obstacles):
        ox0, oy0, ox1, oy1 = o.bounds()
        if ox0 > x1 + pad or ox1 < x0 - pad or oy0 > y1 + pad or oy1 < y0 - pad:
            continue
        if focal_sum_lower_bound(o, u, v) <= budget * (1 + 1e-12):
            kept.append(i)
    return kept


def prune_obstacles(obstacles, u: np.ndarray, v: np.ndarray, budget: float) -> list:
    """The obstacles of :func:`prune_indices` (those that may meet ``E(u, v, budget)``)."""
    obstacles = list(obstacles)
    return [obstacles[i] for i in prune_indices(obstacles, u, v, budget)]


def _edge_frame(u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
    """``(u, |uv|, axes)`` of the edge ``u -> v``: ``axes`` (2, 2) has the unit ``t`` axis along
    the edge (``[1, 0]`` for ``u == v``) and its left normal ``n`` as rows."""
    u = np.asarray(u, float)
    d = np.asarray(v, float) - u
    duv = float(np.hypot(*d))
    e = d / duv if duv > 0 else np.array([1.0, 0.0])
    return u, duv, np.array([e, [-e[1], e[0]]])


def edge_frame_gaps(obstacles, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Per obstacle, the smallest ``r >= 0`` (planning units) at which its bounding box in
    the frame of the edge ``u -> v`` (``t`` along the edge from ``u``, ``n`` across it) meets
    the rectangle ``[-r, |uv| + r] x [-r, r]``; (k,) for k obstacles. Conservative: an
    obstacle with gap ``g`` never meets the rectangle of any half-width below ``g``."""
    u, duv, frame = _edge_frame(u, v)
    out = np.empty(len(obstacles))
    for i, o in enumerate(obstacles):
        lo, hi = o.bounds_in_frame(u, frame)
        out[i] = max(0.0, lo[0] - duv, -hi[0], lo[1], -hi[1])
    return out


def edge_frame_extent(points: np.ndarray, u: np.ndarray, v: np.ndarray) -> float:
    """The smallest ``r >= 0`` (planning units) whose edge-frame rectangle
    ``[-r, |uv| + r] x [-r, r]`` of ``u -> v`` (as in :func:`edge_frame_gaps`) holds every
    point of ``points`` (k, 2)."""
    u, duv, frame = _edge_frame(u, v)
    t, n = ((np.asarray(points, float).reshape(-1, 2) - u) @ frame.T).T
    if not len(t):
        return 0.0
    return float(max(0.0, np.max(-t), np.max(t - duv), np.max(np.abs(n))))


def corridor_indices(obstacles, indices, u: np.ndarray, v: np.ndarray,
                     max_kept: int, min_width: float = 0.0) -> tuple[tuple, float | None]:
    """Cap the obstacles a segment keeps: ``(kept indices, half-width r)``.

    ``indices`` (those :func:`prune_indices` kept) pass unchanged with ``r = None`` when at most
    ``max_kept``. Otherwise ``r`` is the largest half-width whose edge-frame rectangle
    (:func:`edge_frame_gaps`) meets at most ``max_kept`` of them, shrunk by a relative 1e-6 (and
    1e-7 absolute) so that IPOPT's constraint tolerance stays inside; only the obstacles with a
    gap below the unshrunk width are kept. The NLP then holds its interior control points in that
    rectangle (:class:`~pipeline.planning.spline_nlp.SplineShape` ``corridor``); the curve lies in
    their convex hull, so it cannot meet a dropped obstacle. In dense clutter this bounds a
    segment's NLP size whatever the obstacle count, at the price of a narrower search.

    ``min_width`` (planning units): the returned ``r`` is at least this (the joint polish passes
    the edge-frame extent of its warm start's control points, so the warm start lies inside); the
    rectangle may then meet more than ``max_kept`` obstacles, and all of those are kept.
    """
    indices = tuple(indices)
    if len(indices) <= max_kept:
        return indices, None
    obstacles = list(obstacles)
    gaps = edge_frame_gaps([obstacles[i] for i in indices], u, v)
    width = float(np.sort(gaps)[max_kept])
    if min_width > 0:
        # (m + 2e-6 m)(1 - 1e-6) > m and (m + 2e-7) - 1e-7 > m: the shrunk r stays >= min_width
        width = max(width, float(min_width) + max(2e-6 * float(min_width), 2e-7))
    kept = tuple(i for i, g in zip(indices, gaps) if g < width)
    return kept, max(0.0, width - max(1e-6 * width, 1e-7))


# --------------------------------------------------------------------------- segments

def segment_sample_counts(budgets: np.ndarray, n_measurements: int, cfg: RefinementParams) -> np.ndarray:
    """Objective samples ``N_e`` (E,) per segment (see the module docstring)."""
    budgets = np.asarray(budgets, float)
    if cfg.samples == "fixed":
        return np.full(len(budgets), cfg.n_samples)
    if cfg.samples != "proportional":
        raise ValueError(f"refinement.samples must be 'fixed' or 'proportional', got {cfg.samples!r}")
    share = cfg.sample_fraction * n_measurements * budgets / budgets.sum()
    n = np.maximum(cfg.n_min_samples, np.round(share).astype(int))
    n = n + (n % 2)
    return np.minimum(n, cfg.n_max_samples)


def straight_segment(index, u, v, budget, reason, status="", n_kept=0, n_total=0, n_samples=0,
                     iterations=0, solve_time=0.0, build_time=0.0) -> SegmentResult:
    """The straight edge from ``u`` to ``v`` (planning units) as segment ``index`` that was not
    refined, for ``reason``; ``budget`` its allocated length."""
    poly = np.vstack([u, v])
    return SegmentResult(index, poly, float(budget), float(np.linalg.norm(v - u)), False, reason,
                         status, iterations, solve_time, build_time, n_samples, n_kept, n_total,
                         float("nan"))


def bent_control_points(u, v, budget, test_points, weights, n_control, degree):
    """An initial guess bent toward the most poorly covered test point that a curve of
    length ``0.9 budget`` from ``u`` to ``v`` can reach (largest ``weights``); the
    straight edge when none can. Control points (n_control, 2) on ``u -> p -> v``."""
    u, v = np.asarray(u, float), np.asarray(v, float)
    t = np.asarray(test_points, float)
    reach = np.linalg.norm(t - u, axis=1) + np.linalg.norm(t - v, axis=1) <= 0.9 * budget
    if not reach.any():
        return None
    p = t[np.flatnonzero(reach)[np.argmax(np.asarray(weights)[reach])]]
    g = greville_abscissae(n_control, degree)
    a, b = np.linalg.norm(p - u), np.linalg.norm(v - p)
    s = g * (a + b)
    out = np.where((s <= a)[:, None], u + (s / max(a, 1e-12))[:, None] * (p - u),
                   p + ((s - a) / max(b, 1e-12))[:, None] * (v - p))
    out[0], out[-1] = u, v
    return out


def _segment_shape(cfg, kept, n_samples, n_test, n_obs=None, n_cond=0, n_control=None, corridor=False):
    n_circ, polys = obstacle_shape(kept)
    return SplineShape(
        n_control=int(n_control or cfg.n_control), degree=cfg.degree,
        n_samples=sample_slots(n_samples), n_obs=int(n_obs or cfg.n_obs), n_length=cfg.n_length,
        n_test=int(n_test), n_circles=n_circ, polygons=polys,
        polygon_form=cfg.polygon_form, hessian=cfg.hessian,
        length_form=cfg.length_form, obstacle_form=cfg.obstacle_form,
        backend=cfg.backend, n_cond=int(n_cond), corridor=bool(corridor),
    )


def segment_control_count(cfg: RefinementParams, u, v, budget: float) -> int:
    """Control points of a segment: ``n_control``, plus ``extra_control_per_slack`` per unit
    of ``budget / |u - v| - 1`` (a budget much longer than its edge gets a freer
    curve), capped at ``max_control``."""
    duv = max(float(np.linalg.norm(np.asarray(v) - np.asarray(u))), 1e-9)
    extra = cfg.extra_control_per_slack * max(0.0, budget / duv - 1.0)
    return int(min(cfg.max_control, cfg.n_control + int(np.floor(extra))))


def refine_segment(
    index: int,
    u: np.ndarray,
    v: np.ndarray,
    budget: float,
    scenario: Scenario,
    n_samples: int,
    cfg: RefinementParams,
    init_control_points: np.ndarray | None = None,
    nlp_budget: float | None = None,
    bend_weights: np.ndarray | None = None,
    condition_points: np.ndarray | None = None,
    warm_start: tuple | None = None,
    fine_first: bool = False,
) -> SegmentResult:
    """Refine edge ``u -> v`` (2,) into a spline of dense-polyline length ``<= budget``.

    ``cfg`` is ``params.refinement``. Pure apart from the per-process solver
    cache; falls back to the straight edge on any failure (see the module
    docstring). ``nlp_budget`` (default ``budget``) is the length bound given to
    the NLP (the energy form under-uses it, so redistribution raises it); the
    dense check is always against ``budget``. ``init_control_points`` warm-starts
    the first attempt. When an attempt fails (collision, over length, solver),
    it is retried with a finer obstacle check and more clearance, then from an
    initial guess bent toward the test point of largest ``bend_weights``
    (posterior variance), then with a 3% shorter NLP bound; every attempt is
    listed in ``retries``. ``condition_points`` (k, 2): other segments' fixed
    samples, conditioned on through the posterior kernel (coupled refinement).
    ``warm_start``: the :attr:`SegmentResult.warm` of an earlier solve of this segment
    whose solution is ``init_control_points``; when the NLP is the same (same kept
    obstacles and shape) the first attempt starts from its multipliers too. ``fine_first``
    (a re-solve of a segment whose last solve needed a retry): the attempts begin at the
    finer obstacle check.
    """
    u = np.asarray(u, float)
    v = np.asarray(v, float)
    obstacles = list(scenario.obstacles)
    n_total = len(obstacles)
    duv = float(np.linalg.norm(v - u))
    if budget - duv <= cfg.min_slack * max(1.0, duv):
        return straight_segment(index, u, v, budget, "no_slack", n_total=n_total)
    kept_idx = tuple(prune_indices(obstacles, u, v, budget) if cfg.prune else range(n_total))
    corridor = None
    if cfg.max_kept_obstacles is not None:
        kept_idx, corridor = corridor_indices(obstacles, kept_idx, u, v, cfg.max_kept_obstacles)
    kept = [obstacles[i] for i in kept_idx]
    n_test = int(len(scenario.test_points))
    n_cond = 0
    condition = None
    near = None
    if condition_points is not None and len(condition_points):
        # fixed points within near_lengthscales * l of the ellipse E(u, v, budget) (a point at
        # distance d from E has focal sum <= budget + 2 d); at most cond_slots, nearest first
        cp = np.asarray(condition_points, float)
        focal = np.linalg.norm(cp - u, axis=1) + np.linalg.norm(cp - v, axis=1)
        r_near = cfg.near_lengthscales * scenario.kernel.lengthscale
        near = focal <= budget + 2 * r_near
        cap = cfg.cond_slots
        if near.sum() > cap:
            # too many: condition on the cap nearest only (a consistent, approximate
            # model; zeroing the cross-covariance of dropped near points instead could
            # make the Schur complement indefinite). The evaluator judges the step.
            near[np.argsort(np.where(near, focal, np.inf))[cap:]] = False
            cp = cp[near]
            near = np.ones(len(cp), bool)
        condition_points = cp
        n_cond = max(8, padded_count(int(near.sum())))
    n_ctrl = (len(init_control_points) if init_control_points is not None
              else segment_control_count(cfg, u, v, budget))
    ipopt = {"mu_strategy": cfg.mu_strategy, "mu_init": cfg.mu_init}
    if cfg.mu_strategy == "adaptive":
        ipopt["mu_oracle"] = cfg.mu_oracle
    if cfg.hessian == "limited-memory":
        ipopt["limited_memory_max_history"] = cfg.lbfgs_history
    beta = cfg.lse_sharpness / scenario.kernel.lengthscale
    gamma = cfg.softmin_sharpness / scenario.kernel.lengthscale
    if n_cond:
        condition = conditioning_parameters(scenario.kernel, condition_points, scenario.test_points, n_cond, near,
                                            test_weights=scenario.test_weights)
    nb = float(budget if nlp_budget is None else min(nlp_budget, 1.25 * budget))
    # attempts: (clearance, n_obs, init, nlp budget, label)
    clearance = cfg.clearance
    attempts = [(clearance, cfg.n_obs, init_control_points, nb, "first")]
    fine = cfg.n_obs * cfg.retry_obs_factor
    for _ in range(cfg.collision_retries):
        clearance *= cfg.retry_clearance_factor
        attempts.append((clearance, fine, init_control_points, nb, "finer_obstacle_check"))
    if cfg.bent_retries and bend_weights is not None:
        bent = bent_control_points(u, v, budget, scenario.test_points, bend_weights, n_ctrl, cfg.degree)
        if bent is not None:
            attempts.append((clearance, fine, bent, nb, "bent_initial_guess"))
    if cfg.shorter_retry:
        attempts.append((clearance, fine, None, 0.97 * min(nb, budget), "shorter_bound"))
    if fine_first and cfg.collision_retries:
        attempts = attempts[1:]
    solve_time = build = 0.0
    iters, reason, retries, common = 0, None, [], {}
    rescales = cfg.rescale_retries
    pending = deque(attempts)
    first = True
    while pending:
        clr, n_obs, init, nbud, label = pending.popleft()
        shape = _segment_shape(cfg, kept, n_samples, n_test, n_obs=n_obs, n_cond=n_cond, n_control=n_ctrl,
                               corridor=corridor is not None)
        t0 = time.perf_counter()
        nlp = get_spline_nlp(shape, cfg.max_iter, cfg.tol, ipopt)
        build += time.perf_counter() - t0
        warm = None
        if first and warm_start is not None and warm_start[0] == kept_idx and warm_start[1] == shape:
            warm = warm_start[2:]
        first = False
        try:
            sol = nlp.solve(u, v, nbud, scenario.kernel, scenario.test_points, kept, scenario.domain,
                            clearance=clr, beta=beta, gamma=gamma, length_rtol=cfg.length_rtol,
                            n_active=int(n_samples), init_control_points=init, condition=condition,
                            test_weights=scenario.test_weights, warm_start=warm, corridor=corridor)
        except (RuntimeError, ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
            # a solver that raised (CasADi/IPOPT error, NaN in the data): the straight edge
            out = straight_segment(index, u, v, budget, f"solver_error:{type(exc).__name__}: {str(exc)[:120]}",
                                   n_kept=len(kept), n_total=n_total, n_samples=int(n_samples),
                                   iterations=iters, solve_time=solve_time, build_time=build)
            out.retries = tuple(retries)
            return out
        solve_time += sol.solve_time_s
        iters += sol.iterations
        common = dict(status=sol.status, n_kept=len(kept), n_total=n_total, n_samples=int(n_samples),
                      iterations=iters, solve_time=solve_time, build_time=build)
        if label != "first":
            retries.append(label)
        if not (sol.success or sol.status in USABLE_ITERATE_STATUSES):
            reason = f"solver:{sol.status}"
            continue
        poly = nlp.dense_polyline(sol.control_points)
        length = float(np.sum(np.linalg.norm(np.diff(poly, axis=0), axis=1)))
        if length > budget:
            reason = "over_length"
            if rescales > 0:            # length > budget > 0 (a segment without slack returned above)
                # the bound was over-used: the same attempt again from its own solution, the bound
                # scaled by (budget / length)^2 (the length-to-bound ratio of the energy form rises
                # as the curve shortens, so one factor budget / length would still overshoot)
                rescales -= 1
                pending.appendleft((clr, n_obs, sol.control_points, nbud * (budget / length) ** 2,
                                    "rescaled_bound"))
            continue
        if not inside_domain(scenario, poly):
            reason = "outside_domain"
            continue
        if not np.any(segments_collide(obstacles, poly[:-1], poly[1:], CONTACT_TOL)):
            return SegmentResult(index, poly, float(budget), length, True, None, sol.status, iters,
                                 solve_time, build, int(n_samples), len(kept), n_total, sol.objective,
                                 sol.control_points, nbud, tuple(retries),
                                 (kept_idx, shape, sol.lam_x, sol.lam_g), corridor)
        reason = "collision"
    out = straight_segment(index, u, v, budget, reason, **common)
    out.retries = tuple(retries)
    return out


def _refine_before(task, deadline: float | None) -> SegmentResult:
    """``refine_segment(*task)``, or its straight edge (``time_limit``) once ``deadline``
    (``time.time()``, so it holds across worker processes) has passed."""
    if deadline is not None and time.time() >= deadline:
        i, u, v, budget, scen, n_s = task[:6]
        return straight_segment(i, np.asarray(u, float), np.asarray(v, float), budget, "time_limit",
                                n_total=len(scen.obstacles), n_samples=int(n_s))
    return refine_segment(*task)


def _refine_worker(task, deadline=None):
    with one_thread():
        return _refine_before(task, deadline)


def _run_segments(tasks: list, n_jobs: int, time_limit_s: float | None = None) -> list[SegmentResult]:
    """Refine every task; with ``time_limit_s`` (wall clock from now, serial or parallel),
    segments not started in time keep their straight edges (reason ``time_limit``)."""
    deadline = None if time_limit_s is None else time.time() + float(time_limit_s)
    if n_jobs == 1 or len(tasks) <= 1:
        return [_refine_before(t, deadline) for t in tasks]
    from joblib import Parallel, delayed

    set_thread_env()
    return Parallel(n_jobs=n_jobs, backend="loky")(delayed(_refine_worker)(t, deadline) for t in tasks)


# --------------------------------------------------------------------------- method

def assemble(segs: list, scenario: Scenario) -> np.ndarray:
    """The route polyline (k, 2) of consecutive segments, ends exact."""
    pieces = [segs[0].polyline] + [s.polyline[1:] for s in segs[1:]]
    path = np.vstack(pieces)
    path[0], path[-1] = scenario.start, scenario.goal
    return path


def route_objective(scenario: Scenario, path: np.ndarray) -> float:
    """The common evaluator's J of ``path`` (the same function the verifier recomputes)."""
    from ..core.evaluation import evaluate_path

    return float(evaluate_path(scenario, path)[0])


def straight_variances(scenario: Scenario, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Posterior variance (m,) at the test points given the evaluator's samples of the
    straight graph path ``u[0], v[0], ..., v[-1]``, times the test weights (the weights of
    the bent initial guess)."""
    from ..core.evaluation import arc_length_samples
    from ..core.gp import posterior_covariance

    path = np.vstack([u, v[-1:]])
    meas = arc_length_samples(path, scenario.n_measurements)
    var = np.diag(posterior_covariance(scenario.kernel, meas, scenario.test_points)).copy()
    return var if scenario.test_weights is None else var * scenario.test_weights


def straight_receives(scenario: Scenario, rcfg: RefinementParams) -> bool:
    """Whether redistribution hands budget to straight (no-slack) segments too
    (``rcfg.redistribute_straight``; ``"underway"``: when the scenario samples underway,
    so that a longer route takes more measurements)."""
    mode = rcfg.redistribute_straight
    return mode == "always" or (mode == "underway" and scenario.measurement_spacing is not None)


def length_multiplier(seg: SegmentResult) -> float | None:
    """IPOPT's multiplier of ``seg``'s length bound at its last solve (objective units per
    planning unit of NLP bound; > 0 where the bound is active), or None without a solve."""
    if seg.warm is None or seg.warm[3] is None or len(seg.warm[3]) == 0:
        return None
    return float(np.asarray(seg.warm[3]).ravel()[0])


def _curved_multipliers(segs: list) -> list:
    """Per segment of ``segs``: its :func:`length_multiplier` if it is curved (``refined``),
    else None."""
    return [length_multiplier(s) if s.refined else None for s in segs]


def slack_bound_segments(segs: list, tol: float | None) -> set:
    """Indices of the curved segments of ``segs`` whose length multiplier is at most ``tol``
    times the largest one (their bound is slack: more budget would not move their curves);
    an empty set when ``tol`` is None or no segment has a positive multiplier."""
    if tol is None:
        return set()
    lam = _curved_multipliers(segs)
    top = max((x for x in lam if x is not None), default=0.0)
    if top <= 0:
        return set()
    return {int(s.index) for s, x in zip(segs, lam) if x is not None and x <= tol * top}


def share_weights(recv: list, rule: str) -> np.ndarray:
    """Weights (len(recv),) of a redistribution round's shares: the segments' allocations
    (``rule`` ``"allocation"``), or those times their length multipliers (``"multiplier"``: more
    to the segments whose NLP gains most per unit of length; a segment without a multiplier,
    e.g. a straight one, gets the median of the others, and a negative multiplier counts 0)."""
    w = np.array([s.budget for s in recv], float)
    if rule == "allocation":
        return w
    lam = [None if x is None else max(x, 0.0) for x in _curved_multipliers(recv)]
    known = [x for x in lam if x is not None]
    fill = float(np.median(known)) if known else 1.0
    lam = np.array([fill if x is None else x for x in lam])
    if not np.any(lam > 0):
        return w
    return w * lam


def round_shares(recv: list, left: float, min_share: float, w: np.ndarray | None = None) -> tuple[np.ndarray, list]:
    """Shares (len(recv),) of ``left`` planning units for the segments ``recv``, in proportion
    to ``w`` (default: their allocations), and the indices of the segments skipped: a curved
    segment whose share would be below ``min_share`` times its length gets none, and the others
    share its part (repeated until every share left is at least that; a segment of weight 0 is
    skipped too, and skipped segments' entries are 0). A straight segment (``refined`` false:
    with underway sampling its share buys measurements, however small) is never skipped for a
    small share."""
    w = np.array([s.budget for s in recv], float) if w is None else np.asarray(w, float)
    lengths = np.array([s.length for s in recv], float)
    curved = np.array([bool(s.refined) for s in recv])
    keep = w > 0
    while keep.any():
        share = np.where(keep, left * w / w[keep].sum(), 0.0)
        small = keep & curved & (share < min_share * lengths)
        if not small.any():
            break
        keep &= ~small
    if not keep.any():
        share = np.zeros(len(recv))
    return share, [int(s.index) for s, k in zip(recv, keep) if not k]


def redistribute(scenario: Scenario, rcfg: RefinementParams, segs: list, u, v, n_s, log: list,
                 anytime: AnytimeLog | None = None, first_round: int = 0, offer: float = 1.0) -> list:
    """Hand the budget the segments did not use (``B - sum of achieved lengths``: the
    energy bound's slack and the allocations of fallen-back segments) to the refined
    segments in proportion to their allocations, and re-refine those warm-started with
    a raised NLP bound; a round is kept only if the route's J drops. Appends one
    record per round to ``log`` and the route held after each round to ``anytime``.

    With :func:`straight_receives` the segments the allocation left straight (no
    slack, so their allocation is their length) receive too, and are refined cold
    with their new budget.

    Shares follow the allocations, times the length multipliers with ``redistribute_weights``
    ``"multiplier"`` (:func:`share_weights`). A segment whose length bound was slack at its last
    solve (``redistribute_inactive_tol``, :func:`slack_bound_segments`; ``inactive`` in the
    round's record) gets no share, and only the segments the round changes are re-solved: one
    whose share would be below ``redistribute_min_share`` of its length keeps its curve and the
    others share its part (:func:`round_shares`; ``skipped``). A re-solve starts from the
    segment's last IPOPT primal-dual point (``redistribute_warm``), at the finer obstacle check if its last solve needed a retry
    (``resolve_fine_first``); with ``n_jobs > 1`` the re-solves run in parallel.
    A rejected round ends the redistribution unless ``redistribute_backtrack`` > 0: then the
    next round offers that fraction of what the rejected one offered (``offer``: the fraction
    of the unused budget the first round offers). Rounds are numbered from ``first_round`` (a
    caller continuing earlier rounds)."""
    best_j = route_objective(scenario, assemble(segs, scenario))
    straight = straight_receives(scenario, rcfg)
    # a curved segment's re-solve: no cold shorter-bound retry unless asked (it passes no bend
    # weights, so the bent-guess retry never runs here either)
    warm_cfg = rcfg if rcfg.redistribute_cold_retries else rcfg.model_copy(update={"shorter_retry": 0})
    for rnd in range(first_round, first_round + rcfg.redistribute_rounds):
        used = float(sum(s.length for s in segs))
        unused = usable_budget(scenario) - used
        left = unused * offer
        recv = [s for s in segs if s.refined or (straight and s.reason == "no_slack")]
        inactive = slack_bound_segments(recv, rcfg.redistribute_inactive_tol)
        recv = [s for s in recv if s.index not in inactive]
        if left <= rcfg.redistribute_min_fraction * scenario.budget or not recv:
            break
        share, skipped = round_shares(recv, left, rcfg.redistribute_min_share,
                                      share_weights(recv, rcfg.redistribute_weights))
        new = list(segs)
        moves, tasks = [], []
        for s, add in zip(recv, share):
            if int(s.index) in skipped:
                continue
            target = s.length + float(add)
            if not s.refined:      # a straight segment: refined cold with its new budget
                tasks.append((s.index, u[s.index], v[s.index], target, scenario, int(n_s[s.index]), rcfg))
                continue
            ratio = (s.nlp_budget / s.length) if s.length > 0 and np.isfinite(s.nlp_budget) else 1.0
            tasks.append((s.index, u[s.index], v[s.index], target, scenario, int(n_s[s.index]), warm_cfg,
                          s.control_points, target * ratio, None, None,
                          s.warm if rcfg.redistribute_warm else None,
                          bool(rcfg.resolve_fine_first and s.needed_finer_check)))
        if not tasks:
            break
        for t, r in zip(tasks, _run_segments(tasks, rcfg.n_jobs)):
            if r.refined:
                new[r.index] = r
            moves.append({"segment": int(r.index), "from": float(segs[r.index].budget), "to": float(t[3]),
                          "refined": bool(r.refined), "length": float(r.length), "iterations": int(r.iterations)})
        path = assemble(new, scenario)
        j = route_objective(scenario, path)
        accepted = j < best_j
        log.append({"round": rnd, "unused_before": unused, "offered": left, "to_straight": bool(straight),
                    "moves": moves, "skipped": skipped, "inactive": sorted(inactive),
                    "objective_before": best_j, "objective_after": j, "accepted": bool(accepted)})
        if anytime is not None:
            if accepted:
                anytime.record(f"redistribution_{rnd}", path)
            else:
                anytime.record_value(f"redistribution_{rnd}", best_j)
        if not accepted:
            if rcfg.redistribute_backtrack <= 0:
                break
            offer *= rcfg.redistribute_backtrack
            continue
        segs, best_j = new, j
    return segs


@dataclass
class RefinedSegments:
    """Stages (ii) and (iii) of one graph path with E edges (see :func:`refine_segments`).

    ``segments``: one :class:`SegmentResult` per edge, in path order; ``u``, ``v``
    (E, 2): the edges' start and end points (planning units; the path's ends are the
    scenario's exact start and goal); ``n_samples`` (E,): objective samples per
    segment; ``allocation``: the budget split of stage (ii); ``r_kernel``: the kernel's
    influence radius used by it (planning units); ``times``: seconds per step
    (``allocation_s``, ``refinement_s``, ``redistribution_s``; callers add theirs);
    ``redistribution``: one record per redistribution round.
    """

    segments: list
    u: np.ndarray
    v: np.ndarray
    n_samples: np.ndarray
    allocation: AllocationResult
    r_kernel: float
    times: dict
    redistribution: list

    def stages(self) -> dict:
        """The route's stage records of stages (ii) and (iii) (:func:`refinement_stages`)."""
        return refinement_stages(self.segments, self.allocation, self.r_kernel, self.times,
                                 self.redistribution)


def refine_segments(scenario: Scenario, params: PlannerParams, vertex_path,
                    anytime: AnytimeLog | None = None) -> RefinedSegments | None:
    """Stages (ii) and (iii) with retries and redistribution for ``vertex_path``
    (indices into the scenario's graph); None for a trivial path (fewer than two vertices).
    ``anytime``: gets the route held at the end of the allocation (the one held before,
    unchanged), of the refinement and of each redistribution round.
    """
    acfg, rcfg = params.allocation, params.refinement
    if len(vertex_path) < 2:
        return None
    verts = np.asarray(scenario.graph.vertices, float)[np.asarray(vertex_path, int)].copy()
    verts[0], verts[-1] = scenario.start, scenario.goal
    u, v = verts[:-1], verts[1:]
    r_kernel = scenario.kernel.influence_radius(acfg.eps_rel * scenario.kernel.variance)

    t0 = time.perf_counter()
    if acfg.mode == "edge_length":
        alloc = proportional_allocation(u, v, scenario.budget)
    else:
        alloc = allocate_budget(u, v, scenario.test_points, scenario.budget, r_kernel,
                                alpha=acfg.alpha, max_iter=acfg.max_iter, test_weights=scenario.test_weights,
                                max_stretch=acfg.max_stretch)
    t_alloc = time.perf_counter() - t0
    if anytime is not None:
        anytime.record_value("allocation", anytime.best)

    n_s = segment_sample_counts(alloc.lengths, scenario.n_measurements, rcfg)
    weights = straight_variances(scenario, u, v)
    tasks = [(i, u[i], v[i], float(alloc.lengths[i]), scenario, int(n_s[i]), rcfg, None, None, weights)
             for i in range(len(u))]
    t1 = time.perf_counter()
    segs = _run_segments(tasks, rcfg.n_jobs, rcfg.time_limit_s)
    t_ref = time.perf_counter() - t1
    if anytime is not None:
        anytime.record("refinement", assemble(segs, scenario))
    log: list = []
    t2 = time.perf_counter()
    segs = redistribute(scenario, rcfg, segs, u, v, n_s, log, anytime)
    t_red = time.perf_counter() - t2
    times = {"allocation_s": t_alloc, "refinement_s": t_ref, "redistribution_s": t_red}
    return RefinedSegments(segs, u, v, n_s, alloc, r_kernel, times, log)


def refinement_stages(segs: list, alloc: AllocationResult, r_kernel: float, times: dict, log: list) -> dict:
    """Stage records ``allocation``, ``refinement`` (per-segment summaries, fallbacks, retries),
    ``redistribution`` (``log``) and ``timings`` (``times``) of the segments ``segs``."""
    fallbacks = {str(s.index): s.reason for s in segs if not s.refined}
    n_ref = sum(s.refined for s in segs)
    return {
        "allocation": {**alloc.as_dict(), "r_kernel": r_kernel},
        "refinement": {
            "segments": [s.summary() for s in segs],
            "fallbacks": fallbacks,
            "retried": {str(s.index): list(s.retries) for s in segs if s.retries},
            "n_refined": int(n_ref),
            "n_segments": len(segs),
            "obstacles_kept": [s.n_obstacles_kept for s in segs],
            "runtime_s": times["refinement_s"],
            "solve_time_s": [s.solve_time_s for s in segs],
        },
        "redistribution": log,
        "timings": dict(times),
    }


def refine_graph_path(scenario: Scenario, params: PlannerParams, vertex_path) -> PlanResult:
    """Stages (ii) and (iii) for a graph path ``vertex_path`` (indices into the graph).

    The first and last vertices are replaced by the scenario's exact start and
    goal. Returns a :class:`~pipeline.core.routes.PlanResult` whose ``stages`` hold ``allocation``,
    ``refinement`` (per-segment summaries, retries, fallbacks, timings),
    ``redistribution`` (the budget moved after refinement, per round) and ``anytime``
    (the route held at each stage boundary, :class:`~pipeline.planning.anytime.AnytimeLog`).
    """
    anytime = AnytimeLog(scenario)
    out = refine_segments(scenario, params, vertex_path, anytime)
    if out is None:      # start and goal snapped to one vertex: nothing to refine
        return PlanResult(path=np.vstack([scenario.start, scenario.goal]), status="trivial",
                          stages={"refinement": {"n_segments": 0, "fallbacks": {}}, "timings": {},
                                  "anytime": anytime.entries})
    stages = out.stages()
    stages["anytime"] = anytime.entries
    segs = out.segments
    n_ref = stages["refinement"]["n_refined"]
    status = "refined" if n_ref == len(segs) else f"refined_{n_ref}_of_{len(segs)}"
    return PlanResult(path=assemble(segs, scenario), status=status, stages=stages)


def graph_route(scenario: Scenario, vertex_path) -> np.ndarray:
    """The polyline (k, 2) through the graph vertices ``vertex_path``, ends the scenario's
    exact start and goal."""
    path = np.asarray(scenario.graph.vertices, float)[np.asarray(vertex_path, int)].copy()
    path[0], path[-1] = scenario.start, scenario.goal
    return path


def graph_candidates(scenario: Scenario, params: PlannerParams, stages: dict) -> tuple[dict, dict, dict]:
    """The graph routes (always feasible) that :func:`best_of_graph` weighs against a plan:
    ``(routes, objectives, search)``. ``routes``: ``"graph_stage"`` (the graph stage's own path
    in ``stages["graph"]``, within ``graph.budget_fraction * B``), if any, and
    ``"graph_full_budget"`` (the graph-only route: the optimal path within the full budget),
    each a polyline (k, 2); ``objectives``: the J of each (:func:`route_objective`);
    ``search``: the full-budget search's status, gap, explored nodes and runtime, and
    ``call_s``, the seconds of this call.

    With ``graph.budget_fraction == 1`` the graph stage's search was the graph-only one and
    its route is reused; otherwise the full-budget search runs with its own node limit
    (``refinement.graph_safeguard_node_limit``; null: ``graph.node_limit``), so its route
    does not depend on the machine, and a wall-clock safety net
    (``refinement.graph_safeguard_time_limit_s``; null: ``graph.time_limit_s``).
    """
    from .graph_stage import graph_stage

    t0 = time.perf_counter()
    first = stages.get("graph", {}).get("path_vertices")
    cands = {}
    if first is not None:
        cands["graph_stage"] = graph_route(scenario, first)
    if first is None or params.graph.budget_fraction < 1.0:
        rp = params.refinement
        limits = {"time_limit_s": params.graph.time_limit_s if rp.graph_safeguard_time_limit_s is None
                  else rp.graph_safeguard_time_limit_s,
                  "node_limit": params.graph.node_limit if rp.graph_safeguard_node_limit is None
                  else rp.graph_safeguard_node_limit}
        g = graph_stage(scenario, params.with_overrides({"graph": limits}), budget_fraction=1.0)
        cands["graph_full_budget"] = graph_route(scenario, g.path)
        search = {"status": g.status, "gap": float(g.gap), "runtime_s": float(g.runtime_s),
                  "explored": g.stats.get("explored", g.stats.get("scip_nodes"))}
    else:
        cands["graph_full_budget"] = cands["graph_stage"]
        search = {"status": "reused_graph_stage"}
    j = {k: route_objective(scenario, p) for k, p in cands.items()}
    return cands, j, {**search, "call_s": time.perf_counter() - t0}


def best_of_graph(scenario: Scenario, params: PlannerParams, result: PlanResult,
                  anytime: AnytimeLog | None = None, candidates: tuple[dict, dict, dict] | None = None) -> PlanResult:
    """Keep ``result`` unless a graph route (:func:`graph_candidates`, always feasible) scores
    a lower J: the graph-only route (the optimal path within the full budget) or the graph
    stage's own route. The choice is recorded in ``stages['selected']``, the route held then
    in ``anytime``; ``stages["selected"]["search"]`` records the full-budget search.
    ``candidates``: the output of :func:`graph_candidates` for ``result.stages`` when the
    caller already has it (the search is not run twice); its time counts here too.
    """
    if not params.refinement.graph_safeguard:
        return result
    j_res = route_objective(scenario, result.path)
    if candidates is None:
        candidates = graph_candidates(scenario, params, result.stages)
    cands, j, search = candidates
    search = dict(search)
    best = min(j, key=j.get)
    timings = result.stages.setdefault("timings", {})
    timings["safeguard_s"] = search.pop("call_s")
    sel = {"objective_refined": j_res, "objective_graph": j["graph_full_budget"],
           "objective_graph_stage": j.get("graph_stage", float("nan")), "search": search}
    if j[best] < j_res:
        result.stages["selected"] = {"route": best, **sel}
        if anytime is not None:
            anytime.record("safeguard", cands[best])
            result.stages["anytime"] = anytime.entries
        return PlanResult(path=cands[best], status="graph_fallback", stages=result.stages)
    result.stages["selected"] = {"route": "refined", **sel}
    if anytime is not None:
        anytime.record_value("safeguard", min(j_res, anytime.best))
        result.stages["anytime"] = anytime.entries
    return result


def plan_hierarchical(scenario: Scenario, params: PlannerParams) -> PlanResult:
    """The ``hierarchical`` method (:func:`plan_hierarchical_once`) with the graph-fraction
    retry on a fallback (:func:`pipeline.planning.ladder.with_fraction_retry`), on the budget
    ladder (:func:`pipeline.planning.ladder.with_budget_ladder`)."""
    from .ladder import with_budget_ladder, with_fraction_retry

    return with_budget_ladder(partial(with_fraction_retry, plan_hierarchical_once), scenario, params)


def plan_hierarchical_once(scenario: Scenario, params: PlannerParams) -> PlanResult:
    """The ``hierarchical`` method at one budget: graph path, budget allocation, spline refinement.

    The graph stage plans within ``graph.budget_fraction * B``; allocation and
    refinement then share the whole budget ``B`` among the path's edges. The
    route is :func:`pipeline.planning.coupled.coupled_route` without the sweeps
    (the start route that ``hierarchical_coupled`` and ``hierarchical_polish``
    share), then :func:`best_of_graph`. ``stages["anytime"]``: the route held at each
    stage boundary (:class:`~pipeline.planning.anytime.AnytimeLog`).
    """
    from .coupled import coupled_route     # coupled builds on this module's segment refinement

    anytime = AnytimeLog(scenario)
    segs, _, _, stages = coupled_route(scenario, params, sweeps=False, anytime=anytime)
    if segs is None:      # start and goal snapped to one vertex: nothing to refine
        stages.update(refinement={"n_segments": 0, "fallbacks": {}},
                      timings={"graph_s": time.perf_counter() - anytime.t0})
        out = PlanResult(path=np.vstack([scenario.start, scenario.goal]), status="trivial", stages=stages)
    else:
        n_ref = stages["refinement"]["n_refined"]
        status = "refined" if n_ref == len(segs) else f"refined_{n_ref}_of_{len(segs)}"
        out = PlanResult(path=assemble(segs, scenario), status=status, stages=stages)
    return best_of_graph(scenario, params, out, anytime)
