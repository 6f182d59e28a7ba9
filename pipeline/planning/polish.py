"""``hierarchical_polish``: one joint NLP over all segments of a hierarchical route.

Start (``polish.start``): the plain ``hierarchical`` segments (default: graph
stage, allocation, refinement with its retries and redistribution) or the
``hierarchical_coupled`` ones. With ``polish.graph_start``, a graph route of the
safeguard (:func:`~pipeline.planning.refinement.graph_candidates`) that scores a
lower J than the plain ``hierarchical`` start is polished too, as straight
segments between its vertices, and the polished route of lower J is kept (in dense
clutter the refinement can lose to the graph route, and its polish stays above it;
on open maps the refined start's bends can still lead to the better polish;
``stages['polish']['start']`` names the start kept, ``['starts']`` both). Decision variables: every segment's interior
control points (a fallen-back straight segment becomes a straight spline, a
segment longer than ``control_spacing`` lengthscales per interval is refitted
to more control points, up to ``max_control``) and, with ``free_junctions``,
the path's inner vertices, each in a box of half-width ``junction_step``
lengthscales around its vertex (the route may leave the graph's vertices where
the information is). Objective: the posterior trace at the test points given
``min(polish.n_samples, n_measurements)`` samples spread over the route in
proportion to segment length, each standing for ``n_measurements / n_samples``
measurements (``density_noise``: noise variance scaled by the inverse); with as
many samples as measurements the objective is the evaluator's own. Constraints: the
single budget ``sum_e energy_e <= B`` (each dense polyline is no longer than
its energy bound; budget moves between segments), per segment ``length_e <=
current length + margin_e`` with ``margin_e = margin + unused_share x`` its
share of the unused budget, and the smooth obstacle constraints of the
obstacles that may meet the ellipse of the *old* junctions with major axis
``length_e + margin_e + 2 sqrt(2) h`` (``h`` the junction box half-width): a
point whose focal sum to the moved ends is at most ``length_e + margin_e`` has
at most that to the old ends, so no obstacle the segment can reach is pruned
(paper Lemma 2, widened). Where that ellipse keeps more than
``refinement.max_kept_obstacles``, the segment's moving control points (its
interior ones and its free junctions) are held in a rectangle around the old
edge, ``[-r, |uv| + r] x [-r, r]`` in the edge's frame, no narrower than the warm
start's own extent, and only the obstacles that may meet it are kept (the curve
lies in its control points' convex hull; ``stages['polish']['rounds'][k]
['corridors']`` gives each segment's ``r``, null where uncapped). Each segment checks its kept obstacles at
``refinement.n_obs`` points, doubled until they lie at most ``obs_spacing`` times the kept obstacles' median
width apart (``['obs_samples']``): in dense clutter a chord between samples farther apart than an obstacle is
wide passes through it. A round is accepted only if every dense segment
passes the exact collision, length and domain checks and the evaluator's J of
the route drops. When every attempt of a round fails those checks (in clutter, a chord between
obstacle samples cuts a small obstacle), the points 1/2, 1/4, ... (``backtrack`` halvings) of
the way from the warm start to each failed attempt's point are checked the same way, and the best
that lowers J is kept (``stages['polish']['rounds'][k]['backtrack']``: its step); so is the best of
every ``iterate_step``-th IPOPT iterate of the failed attempts that passes them (IPOPT's iterates
need not be feasible, so at an iteration cap an earlier iterate may pass where the last does not;
``['iterate']``: its iteration, each attempt's ``iterates`` record what was checked). Up to
``rounds`` rounds re-prune around the new route while J drops by ``rel_tol``. An attempt that stops at
the iteration cap with a segment over its margin is continued from its last iterate (``cap_retry``). Otherwise the
start route is kept and ``stages['polish']`` says why.
"""
from __future__ import annotations

from functools import partial

import time

import numpy as np

from ..core import interrupts
from ..core.evaluation import arc_length_samples
from ..core.geometry import CONTACT_TOL, segments_collide
from ..core.routes import PlanResult
from ..core.scenario import Scenario, inside_domain
from .anytime import AnytimeLog
from .coupled import coupled_route
from .refinement import (SegmentResult, assemble, best_of_graph, corridor_indices, edge_frame_extent,
                         graph_candidates, prune_indices, redistribute, route_objective, segment_sample_counts,
                         straight_segment, usable_budget)
from .params import PlannerParams, PolishParams
from .bspline import (basis_matrix, dense_polyline, midpoint_parameters, refit_control_points,
                      straight_control_points)
from .spline_nlp import (corridor_rows, iterate_recorder, length_piece, objective_form, objective_piece,
                         obstacle_piece, obstacle_row, padding_points, test_sqrt_weights)

__all__ = ["polish_segments", "plan_hierarchical_polish"]

#: IPOPT's Hessian in the joint NLP (first derivatives only: the NumPy objective serves it).
_HESSIAN = "limited-memory"



def spacing_samples(obstacles, idx, length: float, n_min: int, spacing: float) -> int:
    """Obstacle samples of one segment (``polish.obs_spacing``): ``n_min`` doubled until a curve of
    ``length`` planning units sampled evenly has consecutive samples at most ``spacing`` times the
    median :meth:`~pipeline.core.geometry.Polygon.width` of the obstacles ``obstacles[idx]`` apart;
    at most ``16 n_min`` (doubling keeps the NLP shapes few). ``n_min`` when ``spacing`` is 0 or
    no obstacle is kept."""
    if spacing <= 0 or len(idx) == 0:
        return n_min
    gap = spacing * float(np.median([obstacles[i].width() for i in idx]))
    n = n_min
    while n < 16 * n_min and length / max(n - 1, 1) > gap:
        n *= 2
    return n


def _warm_controls(seg, u, v, n_target: int, n_default: int, degree: int) -> np.ndarray:
    """Control points (n, 2) of segment ``seg`` from ``u`` to ``v`` as the polish's warm start.

    A refined segment keeps its spline, a fallen-back one becomes the straight
    spline of ``n_default`` points; with ``n_target`` more points the curve is
    refitted (least squares on 200 parameters, ends fixed).
    """
    if seg.refined and seg.control_points is not None:
        cp = np.asarray(seg.control_points, float)
    else:
        cp = straight_control_points(u, v, n_default, degree)
    if n_target <= len(cp):
        return cp
    return refit_control_points(cp, n_target, degree)


def polish_control_count(pc: PolishParams, length: float, n_current: int, lengthscale: float) -> int:
    """Control points of a segment of ``length`` in the polish: one interval per
    ``pc.control_spacing`` kernel lengthscales of length (0: keep ``n_current``), at
    least ``n_current``, at most ``pc.max_control``."""
    if pc.control_spacing <= 0:
        return n_current
    want = int(np.ceil(length / (pc.control_spacing * lengthscale))) + 1
    return int(max(n_current, min(pc.max_control, want)))


def polish_segments(scenario: Scenario, params: PlannerParams, segs: list, u, v,
                    anytime: AnytimeLog | None = None) -> tuple[list | None, dict]:
    """The joint NLP (module docstring), repeated for up to ``polish.rounds`` rounds while
    each round lowers J by at least ``polish.rel_tol``. Returns ``(new segments or None, info)``;
    the route held after each round goes to ``anytime``."""
    pc = params.polish
    t0 = time.perf_counter()
    j_cur = route_objective(scenario, assemble(segs, scenario))
    info = {"rounds": [], "objective_before": j_cur}
    cur, u_cur, v_cur, accepted = segs, np.asarray(u, float), np.asarray(v, float), False
    for _ in range(pc.rounds):
        new, rec = _polish_round(scenario, params, cur, u_cur, v_cur, j_cur)
        info["rounds"].append(rec)
        if anytime is not None:
            if new is None:
                anytime.record_value(f"polish_{len(info['rounds']) - 1}", j_cur)
            else:
                anytime.record(f"polish_{len(info['rounds']) - 1}", assemble(new, scenario))
        if new is None:
            break
        j_old, j_cur = j_cur, rec["objective"]
        cur, accepted = new, True
        u_cur = np.array([s.polyline[0] for s in cur])
        v_cur = np.array([s.polyline[-1] for s in cur])
        if j_old - j_cur < pc.rel_tol * j_old:
            break
    info.update(accepted=accepted, runtime_s=time.perf_counter() - t0, objective_after=j_cur)
    return (cur if accepted else None), info


def _polish_round(scenario: Scenario, params: PlannerParams, segs: list, u, v,
                  j_cur: float) -> tuple[list | None, dict]:
    """One build and solve of the joint NLP from ``segs`` (junctions ``u[e], v[e]``, route J ``j_cur``).

    Up to ``polish.attempts`` attempts: after one whose dense polyline cuts an obstacle, the
    clearance is raised ``refinement.retry_clearance_factor`` times and, as in the refinement's
    finer obstacle check, each colliding segment gets ``refinement.retry_obs_factor`` times its
    obstacle samples (the NLP is rebuilt); the other segments keep theirs. After one that stopped
    at ``polish.max_iter`` with a segment over its margin (``polish.cap_retry``), the next
    continues from its last iterate with the same clearance."""
    import casadi as ca

    pc = params.polish
    rc = params.refinement
    t0 = time.perf_counter()
    n_seg = len(segs)
    free = [e for e, s in enumerate(segs) if pc.free_junctions or (s.refined and s.control_points is not None)]
    if not free:
        return None, {"accepted": False, "reason": "no refined segment"}
    lengths = np.array([s.length for s in segs])
    total = float(lengths.sum())
    # never more samples than the route's measurements (then the objective is the evaluator's
    # own); at least one objective sample per segment
    n_slots = max(min(pc.n_samples, int(scenario.n_measurements)), n_seg)
    n_e = np.maximum(1, np.floor(n_slots * lengths / max(total, 1e-12)).astype(int))
    while n_e.sum() > n_slots:
        n_e[np.argmax(n_e)] -= 1
    fixed_pts = [arc_length_samples(segs[e].polyline, int(n_e[e]) + 2)[1:-1]
                 for e in range(n_seg) if e not in free]
    ell = scenario.kernel.lengthscale
    # n_slots objective samples stand for the route's n_measurements: each then carries
    # n_measurements / n_slots measurements' worth of noise averaging (pc.density_noise)
    noise = scenario.kernel.noise_variance
    if pc.density_noise and scenario.n_measurements > n_slots:
        noise = noise * n_slots / scenario.n_measurements
    kern = [ell, scenario.kernel.variance, noise]
    beta_gamma = ca.DM([rc.lse_sharpness / ell, rc.softmin_sharpness / ell])
    d, n_len = rc.degree, rc.n_length
    form = rc.length_form
    dom = scenario.domain
    # junction e (between segments e-1 and e, 1 <= e < n_seg) as variables in a box of
    # half-width h around its vertex: a point of segment e then has focal sum w.r.t. the
    # old ends at most length + 2 sqrt(2) h, so the pruning below stays exact
    h = pc.junction_step * ell if pc.free_junctions else 0.0
    jvars, jx0, jlb, jub = {}, [], [], []
    if h > 0:
        for e in range(1, n_seg):
            jvars[e] = ca.MX.sym(f"j{e}", 2)
            p = np.asarray(u[e], float)
            jx0.append(p)
            jlb.append(np.maximum(p - h, [dom.xmin, dom.ymin]))
            jub.append(np.minimum(p + h, [dom.xmax, dom.ymax]))
    grow = 2.0 * np.sqrt(2.0) * h
    obstacles = list(scenario.obstacles)
    # segment e may grow by margin plus unused_share times its share of the unused budget,
    # of at most max_growth times the route's length per round (rounds offer the rest)
    unused = max(0.0, float(scenario.budget) - total)
    if pc.max_growth is not None:
        unused = min(unused, pc.max_growth * total)
    margins = pc.margin + pc.unused_share * unused * lengths / max(total, 1e-12)
    # per free segment, in order: its control points (MX), count, kept obstacles, corridor
    zs, x_parts, lens, ctrls, shapes, kept_idx, corridors = [], [], [], [], [], [], []
    fixed_rows, x0, lbx, ubx = [], [], [], []     # fixed_rows[k]: (expr, lbg, ubg) of its length and corridor
    for e in free:
        s = segs[e]
        margin = float(margins[e])
        n_cur = len(s.control_points) if (s.refined and s.control_points is not None) else rc.n_control
        n = polish_control_count(pc, s.length + margin, n_cur, ell)
        cp = _warm_controls(s, u[e], v[e], n, rc.n_control, d)
        shapes.append(n)
        z = ca.MX.sym(f"z{e}", 2 * (n - 2))
        zs.append(z)
        a = jvars.get(e, ca.DM(u[e]).T)
        b = jvars.get(e + 1, ca.DM(v[e]).T)
        ctrl = ca.vertcat(ca.reshape(a, 1, 2), ca.reshape(z, 2, n - 2).T, ca.reshape(b, 1, 2))
        ctrls.append(ctrl)
        x_parts.append(ca.mtimes(ca.DM(basis_matrix(n, d, midpoint_parameters(n_e[e]))), ctrl))
        le = length_piece(n, d, n_len, form)(ctrl, ca.DM(u[e]), ca.DM(v[e]))
        lens.append(le)
        fixed_rows.append([(le, [0.0], [s.length + margin])])
        idx = prune_indices(obstacles, u[e], v[e], s.length + margin + grow)
        r = None
        if rc.max_kept_obstacles is not None:
            # too many for one segment: a corridor around the old edge that holds the warm start
            idx, r = corridor_indices(obstacles, idx, u[e], v[e], rc.max_kept_obstacles,
                                      min_width=edge_frame_extent(cp, u[e], v[e]))
        kept_idx.append(idx)
        corridors.append(r)
        if r is not None:
            moving = [i for i in range(n) if 0 < i < n - 1 or (i == 0 and e in jvars)
                      or (i == n - 1 and e + 1 in jvars)]
            duv = float(np.linalg.norm(np.asarray(v[e], float) - np.asarray(u[e], float)))
            k = len(moving)
            pts = ca.vertcat(*[ctrl[i, :] for i in moving])              # (k, 2)
            fixed_rows[-1].append((corridor_rows(ca, ca.vec(pts.T), ca.DM(u[e]), ca.DM(v[e]), k),
                                   [-r] * (2 * k), [duv + r] * k + [r] * k))
        x0.append(cp[1:-1].reshape(-1))
        lbx.append(np.tile([dom.xmin, dom.ymin], n - 2))
        ubx.append(np.tile([dom.xmax, dom.ymax], n - 2))
    n_real = int(sum(n_e[e] for e in free) + sum(len(p) for p in fixed_pts))
    pad = n_slots - n_real
    far = padding_points(pad) if pad > 0 else np.zeros((0, 2))
    xall = ca.vertcat(*x_parts, ca.DM(np.vstack(fixed_pts + [far]) if fixed_pts or pad else np.zeros((0, 2))))
    w = np.concatenate([np.ones(n_real), np.zeros(max(pad, 0))])
    obj = objective_piece(n_slots, n_slots, len(scenario.test_points), objective_form(n_slots, _HESSIAN))
    sw = test_sqrt_weights(scenario.test_points, scenario.test_weights)
    f = obj(xall, ca.DM(kern), ca.DM(scenario.test_points), ca.DM(sw), ca.DM(w), ca.DM(np.eye(n_slots)))
    fixed_len = float(sum(lengths[e] for e in range(n_seg) if e not in free))
    e_start = float(sum(float(s.nlp_budget) if np.isfinite(s.nlp_budget) else s.length for s in (segs[e] for e in free)))
    avail = usable_budget(scenario) - fixed_len
    x = ca.vertcat(*(zs + [jvars[e] for e in sorted(jvars)]))
    opts = {"print_time": False, "show_eval_warnings": False, "ipopt.print_level": 0, "ipopt.sb": "yes",
            "ipopt.max_iter": pc.max_iter, "ipopt.tol": pc.tol,
            "ipopt.constr_viol_tol": 1e-8, "ipopt.hessian_approximation": _HESSIAN,
            "ipopt.limited_memory_max_history": rc.lbfgs_history, "ipopt.linear_solver": "mumps"}

    iterates: list = []                 # (x, f) of every iterate of the current attempt
    callbacks: list = []                # the recorders, alive as long as their solvers

    def recorder(n_x: int, n_g: int):
        """An iteration callback that appends each IPOPT iterate ``(x, f)`` to ``iterates``."""
        cb = iterate_recorder(n_x, n_g, 0)
        cb.sink = lambda xv, fv: iterates.append((xv.copy(), fv))
        callbacks.append(cb)
        return cb

    def build(n_obs: list[int]):
        """The solver with ``n_obs[k]`` obstacle samples on free segment ``k``, its constraint
        bounds ``(lbg, ubg)`` and, per row, whether it is an obstacle row."""
        g, lbg, ubg, obs_rows = [ca.sum1(ca.vertcat(*lens))], [0.0], [np.inf], [False]
        for k, (ctrl, n, idx) in enumerate(zip(ctrls, shapes, kept_idx)):
            for expr, lo, hi in fixed_rows[k]:
                g.append(expr)
                lbg.extend(lo)
                ubg.extend(hi)
                obs_rows.extend([False] * len(lo))
            for i in idx:
                kind, row = obstacle_row(obstacles[i])
                fun = obstacle_piece(kind, n, d, int(n_obs[k]), rc.polygon_form, rc.obstacle_form)
                h_o = fun(ctrl, ca.DM(row), beta_gamma)
                m_o = int(h_o.shape[0])
                g.append(h_o)
                lbg.extend([0.0] * m_o)         # the clearance, set per attempt
                ubg.extend([np.inf] * m_o)
                obs_rows.extend([True] * m_o)
        g_all = ca.vertcat(*g)
        o = dict(opts)
        if pc.iterate_step:
            # every IPOPT iterate of the attempt, for the check of its iterates after a rejection
            o["iteration_callback"] = recorder(int(x.numel()), int(g_all.numel()))
        solver = ca.nlpsol("polish", "ipopt", {"x": x, "f": f, "g": g_all}, o)
        return solver, np.asarray(lbg, float), np.asarray(ubg, float), np.asarray(obs_rows, bool)

    n_obs = [spacing_samples(obstacles, idx, float(segs[e].length + margins[e]), int(rc.n_obs), pc.obs_spacing)
             for e, idx in zip(free, kept_idx)]
    solver, lbg, ubg, obs_rows = build(n_obs)
    t_build = time.perf_counter() - t0
    x0v = np.concatenate(x0 + jx0)
    lbxv, ubxv = np.concatenate(lbx + jlb), np.concatenate(ubx + jub)
    # the energy bound of a warm start is at least its polyline length; start from the sum of
    # the segments' energy bounds when that fits the budget (refitted segments: their length)
    # sum of energy bounds <= avail keeps every polyline within the budget (a polyline is
    # no longer than its energy bound); pc.bound == "start" begins at the warm start's
    # energy bounds and rescales on an overrun instead
    bound = avail if pc.bound == "budget" else min(e_start, avail * e_start / max(total - fixed_len, 1e-12))
    info = {"n_free_segments": len(free), "n_samples": n_real, "obstacles_kept": [len(i) for i in kept_idx],
            "n_control": shapes, "free_junctions": len(jvars), "corridors": corridors, "obs_samples": list(n_obs),
            "build_s": t_build, "objective_before": j_cur, "attempts": []}
    clearance = float(rc.clearance)
    n_junction_vars = 2 * len(jvars)
    x_start = x0v.copy()                # the warm start: the route being polished
    best_back = None                    # (segments, J, step or iteration, kind) of the best fallback point

    def candidate(xv, status: str, iterations: int, f: float):
        """``(segments, reason or None, colliding free-segment positions)`` of the NLP point ``xv``:
        every free segment's dense polyline with the exact margin, domain and collision checks."""
        jpos = xv[len(xv) - n_junction_vars:].reshape(-1, 2) if n_junction_vars else np.zeros((0, 2))
        junction = {e: jpos[i] for i, e in enumerate(sorted(jvars))}
        new, k, bad, hit = list(segs), 0, None, []
        for j, (e, n) in enumerate(zip(free, shapes)):
            s = segs[e]
            a = junction.get(e, np.asarray(u[e], float))
            b = junction.get(e + 1, np.asarray(v[e], float))
            ctrl = np.vstack([a, xv[k:k + 2 * (n - 2)].reshape(n - 2, 2), b])
            k += 2 * (n - 2)
            poly = dense_polyline(ctrl, d, n_len)
            ln = float(np.sum(np.linalg.norm(np.diff(poly, axis=0), axis=1)))
            if ln > s.length + margins[e]:
                bad = "segment_over_margin"
            elif not inside_domain(scenario, poly):
                bad = "outside_domain"
            elif np.any(segments_collide(obstacles, poly[:-1], poly[1:], CONTACT_TOL)):
                hit.append(j)               # a chord cut an obstacle between samples
            new[e] = SegmentResult(e, poly, ln, ln, True, None, status, iterations, 0.0, 0.0,
                                   int(n_e[e]), 0, len(obstacles), f, ctrl, ln, ())
            if bad:
                break
        return new, bad, hit

    def passing(xv, status: str, iterations: int, f: float):
        """``(segments, J)`` of the NLP point ``xv`` when it passes every check of :func:`candidate`
        and its route is within the budget, else None (a fallback point, never rescaled)."""
        new, bad, hit = candidate(xv, status, iterations, f)
        if bad or hit or sum(x.length for x in new) > usable_budget(scenario):
            return None
        return new, route_objective(scenario, assemble(new, scenario))

    def backtrack(xv, status: str, rec: dict):
        """A rejected point ``xv``: the points ``x_start + t (xv - x_start)``, ``t = 1/2, 1/4, ...``
        (``polish.backtrack`` halvings) toward the warm start (the polished route, refitted where
        a segment got more control points, so close to, not always exactly, a route that passed
        the checks). The first that passes every check within the budget, if it lowers J:
        ``(segments, J, t)``, else None. Lengths are convex in the control points, so a mix of two
        points within their margins is within them too; every mix is checked exactly anyway."""
        for k in range(1, pc.backtrack + 1):
            t = 0.5 ** k
            ok = passing(x_start + t * (xv - x_start), status, rec["iterations"], float("nan"))
            if ok is None:
                continue
            new, j = ok
            rec.setdefault("backtracked", []).append({"step": t, "objective": j})
            return (new, j, t) if j < j_cur else None
        return None

    def from_iterates(status: str, rec: dict):
        """A rejected attempt: its IPOPT iterates, every ``polish.iterate_step``-th from the last
        back to the first, each checked as the solver's point is. The one of lowest J that passes
        every check within the budget and lowers J: ``(segments, J, iteration)``, else None.
        IPOPT's iterates need not satisfy the constraints, so an earlier one can pass where the
        last (an iteration cap reached in a tight spot) does not."""
        best, checked, passed = None, 0, 0
        for k in range(len(iterates) - 1, -1, -int(pc.iterate_step)):
            xv_k, f_k = iterates[k]
            ok = passing(np.clip(xv_k, lbxv, ubxv), status, k, f_k)
            checked += 1
            if ok is None:
                continue
            passed += 1
            new, j = ok
            if j < j_cur and (best is None or j < best[1]):
                best = (new, j, k)
        rec["iterates"] = {"recorded": len(iterates), "checked": checked, "passed": passed,
                           **({"kept": best[2], "objective": best[1]} if best else {})}
        return best

    for attempt in range(pc.attempts):
        iterates.clear()
        lbg_a = np.where(obs_rows, clearance, lbg)
        ubg_a = ubg.copy()
        ubg_a[0] = bound                    # row 0: the sum of the energy bounds
        sol = interrupts.guarded(solver, x0=x0v, lbx=lbxv, ubx=ubxv, lbg=lbg_a, ubg=ubg_a)
        st = solver.stats()
        status = str(st.get("return_status"))
        rec = {"status": status, "iterations": int(st.get("iter_count", -1)), "energy_bound": bound,
               "clearance": clearance, "n_obs": int(max(n_obs))}
        info["attempts"].append(rec)
        if not (st.get("success") or status in ("Maximum_Iterations_Exceeded", "Solved_To_Acceptable_Level")):
            rec["reason"] = f"solver:{status}"
            break
        xv = np.clip(np.asarray(sol["x"]).reshape(-1), lbxv, ubxv)
        new, bad, hit = candidate(xv, status, rec["iterations"], float(sol["f"]))
        if not bad and hit:
            bad = "collision"
            rec["colliding_segments"] = [int(free[j]) for j in hit]
        if bad and pc.backtrack:
            found = backtrack(xv, status, rec)
            if found is not None and (best_back is None or found[1] < best_back[1]):
                best_back = found + ("backtrack",)
        if bad and pc.iterate_step:
            found = from_iterates(status, rec)
            if found is not None and (best_back is None or found[1] < best_back[1]):
                best_back = found + ("iterate",)
        if bad:
            rec["reason"] = bad
            if bad == "collision":          # more clearance; the colliding segments: more samples
                clearance *= rc.retry_clearance_factor
                for j in hit:
                    n_obs[j] *= int(rc.retry_obs_factor)
                if attempt + 1 < pc.attempts and rc.retry_obs_factor > 1:
                    t1 = time.perf_counter()
                    solver, lbg, ubg, obs_rows = build(n_obs)
                    info["build_s"] += time.perf_counter() - t1
                if pc.warm_retry:           # from the colliding solution, which is close
                    x0v = xv
                continue
            if bad == "segment_over_margin" and pc.cap_retry and status == "Maximum_Iterations_Exceeded":
                x0v = xv                    # stopped short of feasibility: continue from there
                continue
            break
        ln_total = float(sum(x.length for x in new))
        if ln_total > usable_budget(scenario):
            # the energy bounds moved between segments: first rescale, then the bound
            # that guarantees the budget (each polyline is no longer than its energy bound)
            rec["reason"] = "over_budget"
            n_over = sum(a.get("reason") == "over_budget" for a in info["attempts"])
            bound = avail if n_over > 1 else min(bound * 0.999 * float(scenario.budget) / ln_total, bound)
            continue
        j = route_objective(scenario, assemble(new, scenario))
        rec["objective"] = j
        if j < j_cur and (best_back is None or j <= best_back[1]):
            info.update(accepted=True, objective=j, runtime_s=time.perf_counter() - t0)
            return new, info
        if j >= j_cur:
            rec["reason"] = "no_improvement"
        break
    if best_back is not None:           # a rejected attempt's point pulled back, or one of its iterates
        info.update(accepted=True, objective=best_back[1], runtime_s=time.perf_counter() - t0,
                    **{best_back[3]: best_back[2]})
        return best_back[0], info
    info.update(accepted=False, runtime_s=time.perf_counter() - t0)
    return None, info


def _finish_redistribution(scenario: Scenario, rcfg, segs: list, u, v, stages: dict,
                           anytime: AnytimeLog) -> list:
    """After a failed polish: the redistribution rounds the polish's start skipped
    (``rcfg.redistribute_rounds`` less those run), so that the route falls back to what
    ``hierarchical`` would have held, not to a less refined start. Without
    ``redistribute_backtrack`` it runs only when every round so far was kept (a rejected round
    ends the redistribution, as in :func:`~pipeline.planning.refinement.redistribute`); with it,
    the next round offers what the rounds so far left it. The rounds join
    ``stages["redistribution"]`` and their time ``stages["timings"]["redistribution_s"]``."""
    log = stages.setdefault("redistribution", [])
    left = rcfg.redistribute_rounds - len(log)
    rejected = sum(not r.get("accepted") for r in log)
    if left <= 0 or (rejected and rcfg.redistribute_backtrack <= 0):
        return segs
    t0 = time.perf_counter()
    n_s = segment_sample_counts(np.asarray(stages["allocation"]["lengths"], float), scenario.n_measurements, rcfg)
    more: list = []
    segs = redistribute(scenario, rcfg.model_copy(update={"redistribute_rounds": left}), segs, u, v, n_s, more,
                        anytime, first_round=len(log), offer=rcfg.redistribute_backtrack ** rejected)
    log.extend(more)
    timings = stages.setdefault("timings", {})
    timings["redistribution_s"] = timings.get("redistribution_s", 0.0) + time.perf_counter() - t0
    stages["polish"]["after_failure"] = f"{len(more)} more redistribution round(s), {sum(r['accepted'] for r in more)} kept"
    return segs


def plan_hierarchical_polish(scenario: Scenario, params: PlannerParams) -> PlanResult:
    """The ``hierarchical_polish`` method (``_plan_polish_once``) with the graph-fraction
    retry on a fallback (:func:`pipeline.planning.ladder.with_fraction_retry`), on the budget
    ladder (:func:`pipeline.planning.ladder.with_budget_ladder`)."""
    from .ladder import with_budget_ladder, with_fraction_retry

    return with_budget_ladder(partial(with_fraction_retry, _plan_polish_once), scenario, params)


def _plan_polish_once(scenario: Scenario, params: PlannerParams) -> PlanResult:
    """The ``hierarchical_polish`` method at one budget: the ``polish.start`` route
    (``hierarchical_coupled`` or plain ``hierarchical`` segments), then the joint polish; with
    ``polish.graph_start`` also from the safeguard's graph route when that scores a lower J than
    the start (:func:`_graph_start`), keeping the polished route of lower J."""
    from_coupled = params.polish.start == "coupled"
    rounds = params.polish.redistribute_rounds
    hierarchical_refinement = params.refinement     # with hierarchical's redistribution rounds
    if not from_coupled and rounds is not None:   # the joint polish moves budget between segments itself
        params = params.model_copy(update={"refinement": params.refinement.model_copy(
            update={"redistribute_rounds": rounds})})
    anytime = AnytimeLog(scenario)
    segs, u, v, stages = coupled_route(scenario, params, sweeps=from_coupled, anytime=anytime)
    if segs is None:
        return PlanResult(path=np.vstack([scenario.start, scenario.goal]), status="trivial", stages=stages)
    cands, start = None, None
    if params.polish.graph_start and not from_coupled and params.refinement.graph_safeguard:
        cands = graph_candidates(scenario, params, stages)
        stages.setdefault("timings", {})["graph_start_s"] = cands[2]["call_s"]
        start = _graph_start(scenario, segs, cands[0], cands[1])
    new, info = polish_segments(scenario, params, segs, u, v, anytime)
    info["start"] = "refined"
    if start is not None:
        anytime.record("graph_start", assemble(start[1], scenario))
        new_g, info_g = polish_segments(scenario, params, start[1], start[2], start[3], anytime)
        info_g["start"] = start[0]
        runs = [info, info_g]
        j = [r["objective_after"] if ok is not None else np.inf for r, ok in ((info, new), (info_g, new_g))]
        if j[1] < j[0]:
            new, info = new_g, dict(info_g)
        info.update(objective_refined=runs[0]["objective_before"],     # J of segs, the refined start
                    runtime_s=sum(r["runtime_s"] for r in runs),
                    starts=[{"start": r["start"], "accepted": r["accepted"], "objective_before": r["objective_before"],
                             "objective_after": r["objective_after"], "runtime_s": r["runtime_s"]} for r in runs])
    stages["polish"] = info
    if new is None and not from_coupled:
        segs = _finish_redistribution(scenario, hierarchical_refinement, segs, u, v, stages, anytime)
    status = "polished" if new is not None else "unpolished"
    return best_of_graph(scenario, params, PlanResult(path=assemble(new or segs, scenario), status=status,
                                                      stages=stages), anytime, candidates=cands)


def _graph_start(scenario: Scenario, segs: list, routes: dict, j: dict) -> tuple | None:
    """``(name, segments, u, v)``: the graph route of ``routes`` (name -> polyline (k, 2), with
    its J in ``j``; from :func:`~pipeline.planning.refinement.graph_candidates`) of lowest J as
    straight segments between its vertices (``u[e], v[e]`` the ends of segment ``e``), when that
    J is below the refined route ``segs``'s; else None."""
    j_ref = route_objective(scenario, assemble(segs, scenario))
    name = min(j, key=j.get)
    if not j[name] < j_ref:
        return None
    path = np.asarray(routes[name], float)
    u, v = path[:-1].copy(), path[1:].copy()
    keep = np.linalg.norm(v - u, axis=1) > 0.0          # a repeated vertex is no segment
    u, v = u[keep], v[keep]
    n_obs = len(scenario.obstacles)
    straight = [straight_segment(e, u[e], v[e], float(np.linalg.norm(v[e] - u[e])), "graph_start", n_total=n_obs)
                for e in range(len(u))]
    return name, straight, u, v
