"""Stage (i) as a mixed-integer program: the formulation of Dutta et al. in cvxpy, solved by SCIP.

:func:`solve_miqp` returns the same :class:`~pipeline.planning.graph_search.GraphPathResult`
as the branch-and-bound of :mod:`pipeline.planning.graph_search`, certified by SCIP's
status and dual bound. Practical up to a few dozen vertices; on its time limit it returns
SCIP's best path (or the shortest path) with the dual-bound gap.
"""
from __future__ import annotations

import math
import time
import warnings

import numpy as np
import scipy.sparse as sp

from ..core import interrupts
from ..core.graph import Graph, path_length, shortest_path
from .graph_search import GraphPathResult, TraceOracle, relative_gap, root_bound, setup_problem, trivial_result

__all__ = ["solve_miqp"]


def _big_m(C: np.ndarray, kvt: np.ndarray, noise_variance: float) -> np.ndarray:
    """Valid bounds M (m,) with ``|alpha_ij| <= M_j`` at the optimum for every vertex set.

    For a visited set S the optimal weights are ``alpha_S = C_SS^-1 b_S`` with
    ``b_S = K_{S, t_j}``. By Cauchy interlacing ``lambda_min(C_SS) >=
    lambda_min(C) >= s_eps^2``, hence ``|alpha_ij| <= ||alpha_S||_2 <=
    ||b_S||_2 / lambda_min(C_SS) <= ||K_{V, t_j}||_2 / lambda``, with ``lambda``
    the numerically computed ``lambda_min(C)`` minus a round-off margin, never
    below ``s_eps^2``.
    """
    lam_num = float(np.linalg.eigvalsh(C)[0])
    lam = max(noise_variance, lam_num - 1e-10 * float(np.abs(C).sum()))
    return np.linalg.norm(kvt, axis=0) / lam


def solve_miqp(
    graph: Graph,
    kernel,
    test_points: np.ndarray,
    start: int,
    goal: int,
    budget: float,
    time_limit: float | None = None,
    *,
    weights=None,
    mip_gap: float = 0.0,
    verbose: bool = False,
    node_limit: int | None = None,
) -> GraphPathResult:
    """Globally optimal path from the mixed-integer formulation of Dutta et al. (cvxpy + SCIP).

    Notes
    -----
    **Variables.** ``z_ij`` binary for each directed arc (both directions of every edge,
    except arcs into ``start`` or out of ``goal``, which are fixed to 0 by
    omission); MTZ order ``u_i`` in [0, n-1]; estimator weights ``alpha``
    (n, m).

    **Constraints.**

    * one arc out of start, one into goal; ``in(i) = out(i) <= 1`` elsewhere;
    * ``sum d_ij z_ij <= B``;
    * Miller-Tucker-Zemlin: ``u_j >= u_i + 1 - n (1 - z_ij)``, ``u_start = 0``;
    * big-M linking ``|alpha_ij| <= M_j y_i``, with ``y_start = 1`` and
      ``y_i = in(i)`` (the visited indicator) otherwise; see ``_big_m``
      for how ``M_j`` is derived from the data.

    **Objective.** ``sum_j w_j (alpha_j^T C alpha_j - 2 b_j^T alpha_j + v_j)`` with
    ``C = K_VV + s_eps^2 I``, ``b_j = K_{V, t_j}``, ``v_j = k(t_j, t_j)``. For a
    fixed visited set the minimum over ``alpha`` is ``v_j - b_S^T C_SS^-1 b_S``,
    the posterior variance, so the optimum is the posterior trace. It is
    written as ``sum_j ||R alpha_j||^2`` with ``C = R^T R`` (Cholesky), one
    second-order cone per test point, which cvxpy's SCIP interface accepts.

    ``time_limit`` (s, None: none) is passed to SCIP as ``limits/time`` minus the
    time spent building and compiling the model (at least 0.01 s, so a very small
    limit can be overrun by the compile time); ``weights`` (m,) weight the test
    points' terms (None: all ones); ``node_limit`` (None: none) as ``limits/nodes`` (SCIP's
    status ``nodelimit``); ``mip_gap`` as ``limits/gap``
    (default 0: solve to optimality within SCIP's tolerances). The reported
    ``objective`` is recomputed exactly for the extracted path; the lower
    bound is SCIP's dual bound plus the constant ``sum_j w_j v_j`` (never below
    the branch-and-bound root bound). If SCIP stops without a feasible
    solution the shortest path is returned with ``optimal=False``.
    """
    import cvxpy as cp

    t0 = time.perf_counter()
    prob = setup_problem(graph, kernel, test_points, start, goal, budget, weights)
    if prob.start == prob.goal:
        return trivial_result(prob, "miqp-scip", t0)
    n, s, g = prob.n, prob.start, prob.goal
    oracle = TraceOracle(prob)
    root = root_bound(prob, oracle)
    kvt = kernel(prob.vertices, prob.test_points)                     # (n, m)
    w_t = np.ones(kvt.shape[1]) if prob.weights is None else prob.weights
    v_sum = oracle.prior
    C = oracle.C
    R = np.linalg.cholesky(C).T                                       # C = R^T R
    M = _big_m(C, kvt, kernel.noise_variance)                          # (m,)
    m = kvt.shape[1]

    coo = prob.adj.tocoo()
    arcs = [(int(i), int(j), float(d)) for i, j, d in zip(coo.row, coo.col, coo.data)
            if j != s and i != g]
    a_n = len(arcs)
    # incidence matrices (n, a): arcs leaving / entering each vertex
    src = np.array([a[0] for a in arcs])
    dst = np.array([a[1] for a in arcs])
    out_mat = sp.csr_array((np.ones(a_n), (src, np.arange(a_n))), shape=(n, a_n))
    in_mat = sp.csr_array((np.ones(a_n), (dst, np.arange(a_n))), shape=(n, a_n))
    dlen = np.array([a[2] for a in arcs])

    z = cp.Variable(a_n, boolean=True, name="z")
    u = cp.Variable(n, name="u")
    alpha = cp.Variable((n, m), name="alpha")
    indeg = in_mat @ z
    outdeg = out_mat @ z
    others = [i for i in range(n) if i not in (s, g)]
    e_s = np.zeros(n)
    e_s[s] = 1.0
    y = indeg + e_s                         # visited indicator (in(start) = 0 by omission)
    cons = [
        outdeg[s] == 1,
        indeg[g] == 1,
        dlen @ z <= prob.budget,
        u >= 0, u <= n - 1, u[s] == 0,
        u[dst] >= u[src] + 1 - n * (1 - z),
    ]
    cap = cp.reshape(y, (n, 1), order="C") @ M[None, :]             # (n, m): M_j y_i
    cons += [alpha <= cap, alpha >= -cap]
    if others:
        cons += [indeg[others] == outdeg[others], indeg[others] <= 1]
    if prob.weights is None:
        quad = sum(cp.sum_squares(R @ alpha[:, j]) for j in range(m))
    else:
        quad = sum(float(w_t[j]) * cp.sum_squares(R @ alpha[:, j]) for j in range(m))
    obj = cp.Minimize(quad - 2 * cp.sum(cp.multiply(kvt * w_t, alpha)))
    problem = cp.Problem(obj, cons)

    # Compile once (cvxpy caches the chain), so SCIP's limit is what is left of ``time_limit``.
    data, chain, inverse_data = problem.get_problem_data(cp.SCIP)
    build_s = time.perf_counter() - t0
    scip_params = {} if time_limit is None else {"limits/time": max(0.01, float(time_limit) - build_s)}
    if mip_gap > 0:
        scip_params["limits/gap"] = float(mip_gap)
    if node_limit is not None:
        scip_params["limits/nodes"] = int(node_limit)
    raw = chain.solver.solve_via_data(data, False, verbose, {"scip_params": scip_params})
    model = raw.get("model")
    interrupts.check(model.getStatus() if model is not None else None)    # SCIP stops on SIGINT itself
    offset = float(inverse_data[-1].get("offset", 0.0))   # cvxpy's constant, 0 for this model
    v_sum = v_sum + offset
    cvx_status, err = None, None
    try:
        with warnings.catch_warnings():   # "inaccurate" on time limits; the status is reported
            warnings.simplefilter("ignore", UserWarning)
            problem.unpack_results(raw, chain, inverse_data)
        cvx_status = problem.status
    except cp.error.SolverError as exc:      # e.g. time limit before any feasible solution
        err = str(exc)

    path = None
    if z.value is not None:
        path = _follow_arcs(arcs, z.value, s, g)
    stats = {
        "cvxpy_status": cvx_status, "error": err, "n_arcs": a_n, "n_alpha": n * m,
        "big_m_max": float(M.max()), "root_bound": float(root), "build_s": build_s,
    }
    scip_status = "unknown"
    lower = root
    if model is not None:
        scip_status = str(model.getStatus())

        def finite(x: float) -> float | None:   # SCIP reports +-1e20 ("infinity") when unknown
            x = float(x)
            return None if not math.isfinite(x) or model.isInfinity(abs(x)) else x

        dual, primal, sgap = finite(model.getDualbound()), finite(model.getPrimalbound()), finite(model.getGap())
        stats.update(
            scip_status=scip_status, scip_nodes=int(model.getNNodes()),
            scip_solving_time_s=float(model.getSolvingTime()),
            scip_dual_bound=None if dual is None else dual + v_sum,
            scip_primal_bound=None if primal is None else primal + v_sum,
            scip_gap=sgap,
        )
        if dual is not None:
            lower = max(lower, dual + v_sum)
    if path is None or path_length(prob.adj, path) > prob.budget + 1e-6 * max(1.0, prob.budget):
        stats["fallback"] = "shortest_path" if path is None else "extracted path infeasible"
        path = shortest_path(graph, s, g)
        proven = False
    else:
        proven = scip_status == "optimal"
    objective = prob.objective(path)
    lower = min(lower, objective)
    gap = 0.0 if proven else relative_gap(objective, lower)
    return GraphPathResult(
        path=path, objective=objective, length=path_length(prob.adj, path), optimal=proven,
        gap=float(gap), solver="miqp-scip", status=scip_status, stats=stats,
        runtime_s=time.perf_counter() - t0,
    )


def _follow_arcs(arcs, zval: np.ndarray, s: int, g: int) -> list[int] | None:
    """Path from ``s`` along arcs with ``z > 0.5``; None unless it is a simple s-g path."""
    nxt: dict[int, int] = {}
    for (i, j, _), val in zip(arcs, np.asarray(zval).reshape(-1)):
        if val > 0.5:
            if i in nxt:
                return None
            nxt[i] = j
    path, on = [s], {s}
    while path[-1] != g:
        w = nxt.get(path[-1])
        if w is None or w in on:
            return None
        path.append(w)
        on.add(w)
    return path
