"""``hierarchical_polish``: one joint NLP over all refined segments, from the coupled route.

Decision variables: the interior control points of every refined segment of the
``hierarchical_coupled`` solution (warm start). Objective: the posterior trace
at the test points given ``polish.n_samples`` samples spread over the whole
route in proportion to segment length (refined segments sampled on their
splines, the straight fallen-back segments fixed). Constraints: the single
budget ``sum_e length_e <= B - (fixed lengths)`` (smooth energy bound of each
dense polyline, as in refinement; budget may move between segments), per
segment ``length_e <= current length + polish.margin`` (so each segment stays
in the ellipse of that length and the obstacles pruned for it are all it can
meet, paper Lemma 2), and the smooth obstacle constraints of those obstacles.
The result is accepted only if every dense segment passes the exact collision,
length and domain checks and the evaluator's J of the route drops; otherwise
the coupled route is kept and ``stages['polish']`` says why.
"""
from __future__ import annotations

import time

import numpy as np

from ..core.evaluation import arc_length_samples
from ..core.geometry import CONTACT_TOL, Circle, segments_collide
from ..core.routes import PlanResult
from ..core.scenario import Scenario
from .coupled import coupled_route
from .refinement import SegmentResult, assemble, best_of_graph, prune_obstacles, route_objective
from .params import PlannerParams
from .splines import (_length_function, _objective_function, _obstacle_function, _piece, basis_matrix,
                      face_bucket)

__all__ = ["polish_segments", "plan_hierarchical_polish"]



def _obstacle_row(o) -> tuple:
    """``(kind, row)`` of one obstacle for the cached obstacle pieces."""
    if isinstance(o, Circle):
        return "circle", np.array([o.center[0], o.center[1], o.radius])
    m = len(o.vertices)
    k = face_bucket(m)
    idx = np.concatenate([np.arange(m), np.zeros(k - m, dtype=int)])
    return k, np.concatenate([o.normals[idx, 0], o.normals[idx, 1], o.offsets[idx]])


def polish_segments(scenario: Scenario, params: PlannerParams, segs: list, u, v) -> tuple[list | None, dict]:
    """The joint NLP (module docstring). Returns ``(new segments or None, info)``."""
    import casadi as ca

    pc = params.polish
    rc = params.refinement
    t0 = time.perf_counter()
    free = [e for e, s in enumerate(segs) if s.refined and s.control_points is not None]
    if not free:
        return None, {"accepted": False, "reason": "no refined segment"}
    lengths = np.array([s.length for s in segs])
    total = float(lengths.sum())
    n_slots = pc.n_samples
    n_e = np.maximum(1, np.floor(n_slots * lengths / total).astype(int))
    while n_e.sum() > n_slots:
        n_e[np.argmax(n_e)] -= 1
    fixed_pts = [arc_length_samples(segs[e].polyline, int(n_e[e]) + 2)[1:-1]
                 for e in range(len(segs)) if e not in free]
    kern = [scenario.kernel.lengthscale, scenario.kernel.variance, scenario.kernel.noise_variance]
    beta = rc.lse_sharpness / scenario.kernel.lengthscale
    gamma = rc.softmin_sharpness / scenario.kernel.lengthscale
    d, n_obs, n_len = rc.degree, rc.n_obs, rc.n_length
    form = rc.length_form
    zs, x_parts, g, lbg, ubg, x0, lbx, ubx, lens, info_kept = [], [], [], [], [], [], [], [], [], []
    margin = pc.margin
    for e in free:
        s = segs[e]
        n = len(s.control_points)
        z = ca.MX.sym(f"z{e}", 2 * (n - 2))
        zs.append(z)
        ctrl = ca.vertcat(ca.DM(u[e]).T, ca.reshape(z, 2, n - 2).T, ca.DM(v[e]).T)
        x_parts.append(ca.mtimes(ca.DM(basis_matrix(n, d, (np.arange(n_e[e]) + 0.5) / n_e[e])), ctrl))
        s_dense = np.linspace(0.0, 1.0, n_len + 1)
        d_len = np.diff(basis_matrix(n, d, s_dense), axis=0)
        le = _piece(("length", n, d, n_len, form), lambda: _length_function(ca, n, d_len, form))(
            ctrl, ca.DM(u[e]), ca.DM(v[e]))
        lens.append(le)
        g.append(le)
        lbg.append(0.0)
        ubg.append(s.length + margin)
        b_obs = basis_matrix(n, d, (np.arange(n_obs) + 0.5) / n_obs)
        kept = prune_obstacles(scenario.obstacles, u[e], v[e], s.length + margin)
        info_kept.append(len(kept))
        for o in kept:
            kind, row = _obstacle_row(o)
            key = ("obstacle", kind, n, d, n_obs, rc.polygon_form, rc.obstacle_form)
            fun = _piece(key, lambda: _obstacle_function(ca, kind, b_obs, rc.polygon_form,
                                                         rc.obstacle_form))
            g.append(fun(ctrl, ca.DM(row), ca.DM([beta, gamma])))
            lbg.append(-1.0)            # marks an obstacle row; set to the clearance per attempt
            ubg.append(np.inf)
        x0.append(s.control_points[1:-1].reshape(-1))
        dom = scenario.domain
        lbx.append(np.tile([dom.xmin, dom.ymin], n - 2))
        ubx.append(np.tile([dom.xmax, dom.ymax], n - 2))
    n_real = int(sum(n_e[e] for e in free) + sum(len(p) for p in fixed_pts))
    pad = n_slots - n_real
    far = np.stack([1e4 + 1e3 * np.arange(pad), np.full(pad, 1e4)], axis=1) if pad > 0 else np.zeros((0, 2))
    xall = ca.vertcat(*x_parts, ca.DM(np.vstack(fixed_pts + [far]) if fixed_pts or pad else np.zeros((0, 2))))
    w = np.concatenate([np.ones(n_real), np.zeros(max(pad, 0))])
    obj = _piece(("objective", n_slots, n_slots, len(scenario.test_points)),
                 lambda: _objective_function(ca, n_slots, n_slots, len(scenario.test_points)))
    f = obj(xall, ca.DM(kern), ca.DM(scenario.test_points), ca.DM(w), ca.DM(np.eye(n_slots)))
    fixed_len = float(sum(lengths[e] for e in range(len(segs)) if e not in free))
    e_start = float(sum(float(s.nlp_budget) if np.isfinite(s.nlp_budget) else s.length for s in (segs[e] for e in free)))
    avail = float(scenario.budget) * (1 - 1e-9) - fixed_len
    nlp = {"x": ca.vertcat(*zs), "f": f, "g": ca.vertcat(ca.sum1(ca.vertcat(*lens)), *g)}
    opts = {"print_time": False, "show_eval_warnings": False, "ipopt.print_level": 0, "ipopt.sb": "yes",
            "ipopt.max_iter": pc.max_iter, "ipopt.tol": pc.tol,
            "ipopt.constr_viol_tol": 1e-8, "ipopt.hessian_approximation": "limited-memory",
            "ipopt.limited_memory_max_history": rc.lbfgs_history, "ipopt.linear_solver": "mumps"}
    solver = ca.nlpsol("polish", "ipopt", nlp, opts)
    t_build = time.perf_counter() - t0
    j_cur = route_objective(scenario, assemble(segs, scenario))
    x0v, lbxv, ubxv = np.concatenate(x0), np.concatenate(lbx), np.concatenate(ubx)
    bound = min(e_start, avail * e_start / max(total - fixed_len, 1e-12))
    info = {"n_free_segments": len(free), "n_samples": n_real, "obstacles_kept": info_kept,
            "build_s": t_build, "objective_before": j_cur, "attempts": []}
    lbg = np.asarray(lbg, float)
    obs_rows = lbg < 0
    clearance = rc.clearance
    for attempt in range(pc.attempts):
        lbg_a = np.where(obs_rows, clearance, lbg)
        sol = solver(x0=x0v, lbx=lbxv, ubx=ubxv, lbg=np.concatenate([[0.0], lbg_a]),
                     ubg=np.concatenate([[bound], ubg]))
        st = solver.stats()
        status = str(st.get("return_status"))
        rec = {"status": status, "iterations": int(st.get("iter_count", -1)), "energy_bound": bound,
               "clearance": clearance}
        info["attempts"].append(rec)
        if not (st.get("success") or status in ("Maximum_Iterations_Exceeded", "Solved_To_Acceptable_Level")):
            rec["reason"] = f"solver:{status}"
            break
        z = np.clip(np.asarray(sol["x"]).reshape(-1), lbxv, ubxv)
        new, k, bad = list(segs), 0, None
        for e in free:
            s = segs[e]
            n = len(s.control_points)
            ctrl = np.vstack([u[e], z[k:k + 2 * (n - 2)].reshape(n - 2, 2), v[e]])
            k += 2 * (n - 2)
            poly = basis_matrix(n, d, np.linspace(0.0, 1.0, n_len + 1)) @ ctrl
            poly[0], poly[-1] = u[e], v[e]
            ln = float(np.sum(np.linalg.norm(np.diff(poly, axis=0), axis=1)))
            if ln > s.length + margin:
                bad = "segment_over_margin"
            elif not np.all(scenario.domain.contains(poly)):
                bad = "outside_domain"
            elif np.any(segments_collide(scenario.obstacles, poly[:-1], poly[1:], CONTACT_TOL)):
                bad = "collision"
            new[e] = SegmentResult(e, poly, ln, ln, True, None, status, rec["iterations"], 0.0, 0.0,
                                   int(n_e[e]), 0, len(scenario.obstacles), float(sol["f"]), ctrl, ln, ())
            if bad:
                break
        if bad:
            rec["reason"] = bad
            if bad == "collision":          # a chord cut an obstacle between samples: more clearance
                clearance *= rc.retry_clearance_factor
                continue
            break
        ln_total = float(sum(x.length for x in new))
        if ln_total > float(scenario.budget) * (1 - 1e-9):
            # the energy bounds moved between segments: first rescale, then the bound
            # that guarantees the budget (each polyline is no longer than its energy bound)
            rec["reason"] = "over_budget"
            n_over = sum(a.get("reason") == "over_budget" for a in info["attempts"])
            bound = avail if n_over > 1 else min(bound * 0.999 * float(scenario.budget) / ln_total, bound)
            continue
        j = route_objective(scenario, assemble(new, scenario))
        rec["objective"] = j
        if j < j_cur:
            info.update(accepted=True, objective_after=j, runtime_s=time.perf_counter() - t0)
            return new, info
        rec["reason"] = "no_improvement"
        break
    info.update(accepted=False, runtime_s=time.perf_counter() - t0)
    return None, info


def plan_hierarchical_polish(scenario: Scenario, params: PlannerParams) -> PlanResult:
    """The ``hierarchical_polish`` method: ``hierarchical_coupled``, then the joint polish."""
    segs, u, v, stages = coupled_route(scenario, params)
    if segs is None:
        return PlanResult(path=np.vstack([scenario.start, scenario.goal]), status="trivial", stages=stages)
    new, info = polish_segments(scenario, params, segs, u, v)
    stages["polish"] = info
    status = "polished" if new is not None else "coupled_unpolished"
    return best_of_graph(scenario, params, PlanResult(path=assemble(new or segs, scenario), status=status,
                                                      stages=stages))
