"""Stage (i): the globally optimal informative path on a graph.

Given an undirected straight-line :class:`~pipeline.scenario.Graph`, a start and a
goal vertex and a length budget ``B`` (planning units), find the simple path
``P = (start, ..., goal)`` with total edge length ``<= B`` that minimises

    f(P) = Tr(K_TT - K_TP (K_PP + s_eps^2 I)^-1 K_PT),

the trace of the GP posterior covariance at the test points ``T`` (m, 2) with
one noisy measurement at every vertex of the path (start and goal included).
This is the graph stage of Iskandar et al., following Dutta et al.

Two globally optimal solvers with open-source back ends are provided:

* :func:`branch_and_bound` -- an exact depth-first branch-and-bound over simple
  paths (pure numpy/scipy). Its certificate is the node count and the gap
  between the incumbent and the smallest open lower bound.
* :func:`solve_miqp` -- the mixed-integer (convex quadratic) formulation of
  Dutta et al. in cvxpy, solved by SCIP. Its certificate is SCIP's status and
  dual bound.

:func:`brute_force` enumerates every simple path (for tests) and
:func:`solve_graph_stage` is the entry point that also snaps start/goal points
to graph vertices. Every solver returns a :class:`GraphPathResult`; every
input problem is reported as a :class:`GraphError`.

The module is pure: no I/O, no global state, deterministic results.
"""
from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.linalg import lapack
from scipy.sparse.csgraph import dijkstra

from ..core import interrupts
from ..core.gp import posterior_trace
from ..core.graph import (Graph, GraphError, adjacency, check_graph, check_vertex, delaunay_graph, neighbours,
                          path_length, shortest_path, shortest_path_lengths, snap_to_vertex)

__all__ = [
    "GraphError",
    "GraphPathResult",
    "snap_to_vertex",
    "shortest_path_lengths",
    "shortest_path",
    "delaunay_graph",
    "branch_and_bound",
    "solve_miqp",
    "brute_force",
    "solve_graph_stage",
]

#: Relative slack on the budget: a path of length ``L`` is feasible iff
#: ``L <= B + BUDGET_RTOL * max(1, B)`` (absorbs summation round-off only).
BUDGET_RTOL = 1e-9

#: Branch-and-bound prunes a node when ``bound >= incumbent * (1 - PRUNE_RTOL)``,
#: i.e. its "optimal" result is optimal to this relative accuracy.
PRUNE_RTOL = 1e-10


@dataclass(frozen=True)
class GraphPathResult:
    """Result of a graph-stage solver.

    Attributes
    ----------
    path : list[int]
        Vertex indices from start to goal (a simple path).
    objective : float
        Posterior-covariance trace at the test points with measurements at
        every vertex of ``path`` (field units squared), computed with
        :func:`pipeline.gp.posterior_trace`.
    length : float
        Total edge length of ``path`` (planning units).
    optimal : bool
        True when the solver proved ``path`` globally optimal.
    gap : float
        Relative optimality gap ``(objective - lower_bound) / objective``;
        0 when proven optimal.
    solver : str
        ``"bnb"``, ``"miqp-scip"`` or ``"brute-force"``.
    status : str
        Solver status (``"optimal"``, ``"time_limit"``, SCIP's status string...).
    stats : dict
        JSON-ready solver certificate (node counts, bounds, SCIP statistics).
    runtime_s : float
        Wall-clock time of the solve in seconds.
    """

    path: list
    objective: float
    length: float
    optimal: bool
    gap: float
    solver: str
    status: str
    stats: dict = field(default_factory=dict)
    runtime_s: float = 0.0


# --------------------------------------------------------------------------- graph helpers

def _budget_slack(budget: float) -> float:
    return BUDGET_RTOL * max(1.0, abs(budget))


def _check_budget(budget) -> float:
    try:
        b = float(budget)
    except (TypeError, ValueError):
        raise GraphError(f"budget must be a number, got {budget!r}") from None
    if not math.isfinite(b) or b < 0:
        raise GraphError(f"budget must be finite and >= 0, got {budget!r}")
    return b


def _check_points(test_points) -> np.ndarray:
    t = np.asarray(test_points, dtype=float)
    if t.ndim != 2 or t.shape[1] != 2 or t.shape[0] < 1:
        raise GraphError(f"test_points must have shape (m, 2) with m >= 1, got {t.shape}")
    if not np.all(np.isfinite(t)):
        raise GraphError("test_points contain non-finite values")
    return t


# --------------------------------------------------------------------------- problem setup

@dataclass
class _Problem:
    """Validated data shared by the solvers (private)."""

    vertices: np.ndarray          # (n, 2)
    test_points: np.ndarray       # (m, 2)
    start: int
    goal: int
    budget: float
    adj: sp.csr_array             # (n, n) edge lengths
    dist: np.ndarray              # (n, n) all-pairs shortest-path lengths
    kernel: object

    @property
    def n(self) -> int:
        return self.vertices.shape[0]

    @property
    def dist_goal(self) -> np.ndarray:
        return self.dist[:, self.goal]

    def objective(self, path: list[int]) -> float:
        return posterior_trace(self.kernel, self.vertices[np.asarray(path, dtype=int)], self.test_points)


def _setup(graph, kernel, test_points, start, goal, budget) -> _Problem:
    """Validate inputs and raise :class:`GraphError` if no path fits the budget."""
    v, _, _ = check_graph(graph)
    start = check_vertex(graph, start, "start")
    goal = check_vertex(graph, goal, "goal")
    budget = _check_budget(budget)
    t = _check_points(test_points)
    if not (getattr(kernel, "noise_variance", 0) > 0):
        raise GraphError("kernel.noise_variance must be > 0")
    adj = adjacency(graph)
    dist = dijkstra(adj, directed=False)
    sp_len = float(dist[start, goal])
    if not math.isfinite(sp_len):
        raise GraphError(f"goal vertex {goal} is not reachable from start vertex {start} on the graph")
    if sp_len > budget + _budget_slack(budget):
        raise GraphError(
            f"no path within budget {budget:.6g}: the shortest start-goal distance "
            f"on the graph is {sp_len:.6g}"
        )
    return _Problem(v, t, start, goal, budget, adj, dist, kernel)


def _diag_kernel(kernel, t: np.ndarray, chunk: int = 512) -> np.ndarray:
    """Prior variances diag K(t, t) (m,) without forming the full m x m matrix."""
    out = np.empty(t.shape[0])
    for lo in range(0, t.shape[0], chunk):
        blk = t[lo:lo + chunk]
        out[lo:lo + chunk] = np.diag(kernel(blk, blk))
    return out


class _TraceOracle:
    """Posterior trace of arbitrary vertex subsets, cached by bitmask.

    Precomputes ``C = K_VV + s_eps^2 I`` (n, n) and ``G = K_VT K_TV`` (n, n), so
    ``Tr post(S) = sum(v) - Tr(C_SS^-1 G_SS)`` costs O(|S|^3), independent of m.
    """

    def __init__(self, prob: _Problem):
        kvt = prob.kernel(prob.vertices, prob.test_points)
        self.C = prob.kernel(prob.vertices, prob.vertices) + prob.kernel.noise_variance * np.eye(prob.n)
        self.G = kvt @ kvt.T
        self.prior = float(_diag_kernel(prob.kernel, prob.test_points).sum())
        self.cache: dict[int, float] = {}
        self.misses = 0

    def trace(self, mask: int, members: np.ndarray) -> float:
        """Trace for the set with bitmask ``mask`` and boolean membership (n,)."""
        val = self.cache.get(mask)
        if val is None:
            idx = members.nonzero()[0]
            c_ss = self.C.take(idx, 0).take(idx, 1)
            g_ss = self.G.take(idx, 0).take(idx, 1)
            _, x, info = lapack.dposv(c_ss, g_ss, overwrite_a=1, overwrite_b=1)
            if info != 0:   # cannot happen for C >= s_eps^2 I; fall back to a safe solve
                x = np.linalg.solve(self.C[idx][:, idx], self.G[idx][:, idx])
            val = self.prior - float(x.trace())
            self.cache[mask] = val
            self.misses += 1
        return val


def _mask(members: np.ndarray) -> int:
    """Python-int bitmask of a boolean membership vector (any n)."""
    return int.from_bytes(np.packbits(members, bitorder="little").tobytes(), "little")


def _trivial(prob: _Problem, solver: str, t0: float) -> GraphPathResult:
    """start == goal: the one-vertex path of length 0 is the only simple path."""
    return GraphPathResult(
        path=[prob.start], objective=prob.objective([prob.start]), length=0.0, optimal=True,
        gap=0.0, solver=solver, status="optimal", stats={"trivial": True},
        runtime_s=time.perf_counter() - t0,
    )


def _root_bound(prob: _Problem, oracle: _TraceOracle) -> float:
    """Lower bound on every feasible path: trace with all vertices on some start-goal walk <= B."""
    members = prob.dist[prob.start] + prob.dist_goal <= prob.budget + _budget_slack(prob.budget)
    members[prob.start] = True
    return oracle.trace(_mask(members), members)


def _rel_gap(objective: float, lower: float) -> float:
    return max(0.0, (objective - lower) / max(abs(objective), 1e-300))


# --------------------------------------------------------------------------- branch and bound

def branch_and_bound(
    graph: Graph,
    kernel,
    test_points: np.ndarray,
    start: int,
    goal: int,
    budget: float,
    time_limit: float = 60.0,
) -> GraphPathResult:
    """Globally optimal simple start-goal path within the budget, by branch-and-bound.

    Parameters
    ----------
    graph : undirected graph, vertices (n, 2), edges (e, 2).
    kernel : GP kernel, callable ``kernel(a (p, 2), b (q, 2)) -> (p, q)`` with
        attribute ``noise_variance`` (e.g. :class:`pipeline.gp.SEKernel`).
    test_points : (m, 2) points where the posterior trace is measured.
    start, goal : vertex indices.
    budget : maximum total edge length (planning units).
    time_limit : wall-clock limit in seconds; on expiry the incumbent is
        returned with ``optimal=False`` and its certified gap.

    Method
    ------
    Depth-first search over simple paths from ``start``. A node is a partial
    path ``(start, ..., c)`` of length ``L``; with remaining budget
    ``r = B - L``:

    * *budget pruning*: a child ``w`` is kept only if
      ``d(c, w) + dist(w, goal) <= r`` (graph shortest-path distances);
    * *bound*: measurements only lower the trace, so the trace with the path's
      vertices plus every vertex ``w`` with ``dist(c, w) + dist(w, goal) <= r``
      (all vertices any completion can visit) is a lower bound on the subtree.
      Bounds are cached by vertex-set bitmask and cost O(n^3) on a miss;
    * *dominance*: a partial path with the same end vertex and vertex set as
      one seen before, but no shorter, is pruned (its completions are a subset
      of the earlier one's and have the same objectives);
    * children are pushed best-bound-first, so the first dive is a greedy
      descent; the shortest path is the initial incumbent.

    The search is exact up to ``PRUNE_RTOL`` relative. ``stats`` holds the node
    counts and bounds; ``gap`` is ``(incumbent - min open bound) / incumbent``.
    Raises :class:`GraphError` on invalid input or if no path fits the budget.
    """
    t0 = time.perf_counter()
    prob = _setup(graph, kernel, test_points, start, goal, budget)
    if prob.start == prob.goal:
        return _trivial(prob, "bnb", t0)
    deadline = t0 + max(0.0, float(time_limit))
    n, s, g = prob.n, prob.start, prob.goal
    slack = _budget_slack(prob.budget)
    oracle = _TraceOracle(prob)
    nbrs = neighbours(prob.adj)
    dist_goal = prob.dist_goal
    # via[w, x] = dist(w, x) + dist(x, goal): x is still visitable from w iff via <= remaining
    via = prob.dist + dist_goal[None, :]

    inc_path = shortest_path(graph, s, g)
    inc_mask = np.zeros(n, dtype=bool)
    inc_mask[inc_path] = True
    incumbent = oracle.trace(_mask(inc_mask), inc_mask)
    root = _root_bound(prob, oracle)
    counts = dict(explored=0, pruned_bound=0, pruned_budget=0, pruned_dominance=0,
                  leaves=0, incumbent_updates=0)
    seen: dict[tuple[int, int], float] = {}
    seen_cap = 5_000_000

    # stack items: (bound, path tuple, mask int, used length)
    start_bits = 1 << s
    stack = [(root, (s,), start_bits, 0.0)]
    timed_out = False
    while stack:
        if time.perf_counter() > deadline:
            timed_out = True
            break
        bound, path, mask, used = stack.pop()
        if bound >= incumbent * (1.0 - PRUNE_RTOL):
            counts["pruned_bound"] += 1
            continue
        counts["explored"] += 1
        cur = path[-1]
        remaining = prob.budget - used
        children = []
        cand = [(w, d) for w, d in nbrs[cur] if not (mask >> w) & 1]
        for w, d in cand:
            if d + dist_goal[w] > remaining + slack:
                counts["pruned_budget"] += 1
                continue
            new_mask = mask | (1 << w)
            new_used = used + d
            if w == g:
                counts["leaves"] += 1
                members = np.zeros(n, dtype=bool)
                members[list(path)] = True
                members[g] = True
                val = oracle.trace(new_mask, members)
                if val < incumbent * (1.0 - PRUNE_RTOL):
                    incumbent, inc_path = val, list(path) + [g]
                    counts["incumbent_updates"] += 1
                continue
            key = (w, new_mask)
            prev = seen.get(key)
            if prev is not None and prev <= new_used + slack:
                counts["pruned_dominance"] += 1
                continue
            if prev is not None or len(seen) < seen_cap:
                seen[key] = new_used
            members = via[w] <= (remaining - d) + slack
            members[list(path)] = True
            members[w] = True
            b = oracle.trace(_mask(members), members)
            if b >= incumbent * (1.0 - PRUNE_RTOL):
                counts["pruned_bound"] += 1
                continue
            children.append((b, path + (w,), new_mask, new_used))
        children.sort(key=lambda c: -c[0])   # best (lowest) bound popped first
        stack.extend(children)

    open_bounds = [b for b, *_ in stack if b < incumbent * (1.0 - PRUNE_RTOL)]
    lower = min(open_bounds) if timed_out and open_bounds else incumbent
    lower = min(max(lower, root), incumbent)
    gap = _rel_gap(incumbent, lower) if timed_out else 0.0
    optimal = not timed_out or gap == 0.0
    stats = dict(counts)
    stats.update(
        root_bound=float(root), lower_bound=float(lower), open_nodes=len(open_bounds) if timed_out else 0,
        trace_evaluations=oracle.misses, cache_size=len(oracle.cache),
        n_vertices=n, n_edges=int(prob.adj.nnz // 2), budget=prob.budget,
        shortest_distance=float(prob.dist[s, g]),
    )
    return GraphPathResult(
        path=[int(i) for i in inc_path], objective=prob.objective(inc_path),
        length=path_length(prob.adj, inc_path), optimal=optimal, gap=float(gap), solver="bnb",
        status="optimal" if optimal else "time_limit", stats=stats,
        runtime_s=time.perf_counter() - t0,
    )


# --------------------------------------------------------------------------- brute force

def brute_force(
    graph: Graph,
    kernel,
    test_points: np.ndarray,
    start: int,
    goal: int,
    budget: float,
) -> GraphPathResult:
    """Optimum by enumerating every simple start-goal path of length <= ``budget``.

    Exponential; meant for small test graphs. The only pruning is on the
    length already used (edge lengths are non-negative). Each path is scored
    with :func:`pipeline.gp.posterior_trace`. ``stats`` holds ``n_paths``
    (feasible paths), ``optimal_paths`` (all paths within 1e-9 relative of the
    best) and ``runner_up`` (best objective of a path with a different vertex
    set, or None).
    """
    t0 = time.perf_counter()
    prob = _setup(graph, kernel, test_points, start, goal, budget)
    if prob.start == prob.goal:
        return _trivial(prob, "brute-force", t0)
    limit = prob.budget + _budget_slack(prob.budget)
    nbrs = neighbours(prob.adj)
    scored: list[tuple[float, list[int], float]] = []

    def visit(path: list[int], on: set, used: float) -> None:
        cur = path[-1]
        if cur == prob.goal:
            scored.append((prob.objective(path), list(path), used))
            return
        for w, d in nbrs[cur]:
            if w not in on and used + d <= limit:
                path.append(w)
                on.add(w)
                visit(path, on, used + d)
                on.discard(w)
                path.pop()

    visit([prob.start], {prob.start}, 0.0)
    scored.sort(key=lambda r: r[0])
    best_obj, best_path, best_len = scored[0]
    thresh = best_obj * (1 + 1e-9)
    optimal_paths = [p for o, p, _ in scored if o <= thresh]
    best_set = set(best_path)
    runner_up = next((o for o, p, _ in scored if set(p) != best_set), None)
    return GraphPathResult(
        path=best_path, objective=best_obj, length=best_len, optimal=True, gap=0.0,
        solver="brute-force", status="optimal",
        stats={"n_paths": len(scored), "optimal_paths": optimal_paths,
               "runner_up": None if runner_up is None else float(runner_up)},
        runtime_s=time.perf_counter() - t0,
    )


# --------------------------------------------------------------------------- MIQP (Dutta et al.)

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
    time_limit: float = 60.0,
    *,
    mip_gap: float = 0.0,
    verbose: bool = False,
) -> GraphPathResult:
    """Globally optimal path from the mixed-integer formulation of Dutta et al. (cvxpy + SCIP).

    Variables
    ---------
    ``z_ij`` binary for each directed arc (both directions of every edge,
    except arcs into ``start`` or out of ``goal``, which are fixed to 0 by
    omission); MTZ order ``u_i`` in [0, n-1]; estimator weights ``alpha``
    (n, m).

    Constraints
    -----------
    * one arc out of start, one into goal; ``in(i) = out(i) <= 1`` elsewhere;
    * ``sum d_ij z_ij <= B``;
    * Miller-Tucker-Zemlin: ``u_j >= u_i + 1 - n (1 - z_ij)``, ``u_start = 0``;
    * big-M linking ``|alpha_ij| <= M_j y_i``, with ``y_start = 1`` and
      ``y_i = in(i)`` (the visited indicator) otherwise; see :func:`_big_m`
      for how ``M_j`` is derived from the data.

    Objective
    ---------
    ``sum_j (alpha_j^T C alpha_j - 2 b_j^T alpha_j + v_j)`` with
    ``C = K_VV + s_eps^2 I``, ``b_j = K_{V, t_j}``, ``v_j = k(t_j, t_j)``. For a
    fixed visited set the minimum over ``alpha`` is ``v_j - b_S^T C_SS^-1 b_S``,
    the posterior variance, so the optimum is the posterior trace. It is
    written as ``sum_j ||R alpha_j||^2`` with ``C = R^T R`` (Cholesky), one
    second-order cone per test point, which cvxpy's SCIP interface accepts.

    ``time_limit`` (s) is passed to SCIP as ``limits/time`` minus the time
    spent building and compiling the model (at least 0.01 s, so a very small
    limit can be overrun by the compile time); ``mip_gap`` as ``limits/gap``
    (default 0: solve to optimality within SCIP's tolerances). The reported
    ``objective`` is recomputed exactly for the extracted path; the lower
    bound is SCIP's dual bound plus the constant ``sum_j v_j`` (never below
    the branch-and-bound root bound). If SCIP stops without a feasible
    solution the shortest path is returned with ``optimal=False``.
    """
    import cvxpy as cp

    t0 = time.perf_counter()
    prob = _setup(graph, kernel, test_points, start, goal, budget)
    if prob.start == prob.goal:
        return _trivial(prob, "miqp-scip", t0)
    n, s, g = prob.n, prob.start, prob.goal
    oracle = _TraceOracle(prob)
    root = _root_bound(prob, oracle)
    kvt = kernel(prob.vertices, prob.test_points)                     # (n, m)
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
    quad = sum(cp.sum_squares(R @ alpha[:, j]) for j in range(m))
    obj = cp.Minimize(quad - 2 * cp.sum(cp.multiply(kvt, alpha)))
    problem = cp.Problem(obj, cons)

    # Compile once (cvxpy caches the chain), so SCIP's limit is what is left of ``time_limit``.
    data, chain, inverse_data = problem.get_problem_data(cp.SCIP)
    build_s = time.perf_counter() - t0
    scip_params = {"limits/time": max(0.01, float(time_limit) - build_s)}
    if mip_gap > 0:
        scip_params["limits/gap"] = float(mip_gap)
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
    gap = 0.0 if proven else _rel_gap(objective, lower)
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


# --------------------------------------------------------------------------- entry point

def solve_graph_stage(
    graph: Graph,
    kernel,
    test_points: np.ndarray,
    start_point: np.ndarray,
    goal_point: np.ndarray,
    budget: float,
    method: str = "bnb",
    time_limit: float = 60.0,
    snap_tol: float = 1e-6,
) -> GraphPathResult:
    """Snap start/goal points (2,) to graph vertices and solve stage (i).

    ``method`` is ``"bnb"`` (:func:`branch_and_bound`) or ``"miqp"``
    (:func:`solve_miqp`). Raises :class:`GraphError` if a point has no vertex
    within ``snap_tol``, the method is unknown, or no path fits the budget.
    """
    solvers = {"bnb": branch_and_bound, "miqp": solve_miqp}
    if method not in solvers:
        raise GraphError(f"unknown graph method {method!r}; choose one of {sorted(solvers)}")
    v, _, _ = check_graph(graph)
    try:
        s = snap_to_vertex(v, start_point, snap_tol)
    except GraphError as exc:
        raise GraphError(f"start: {exc}") from None
    try:
        g = snap_to_vertex(v, goal_point, snap_tol)
    except GraphError as exc:
        raise GraphError(f"goal: {exc}") from None
    return solvers[method](graph, kernel, test_points, s, g, budget, time_limit=time_limit)
