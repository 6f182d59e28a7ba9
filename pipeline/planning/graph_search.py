"""Stage (i): the informative path on a graph, exact when it can be and anytime when it cannot.

Given an undirected straight-line :class:`~pipeline.core.graph.Graph`, a start and a
goal vertex and a length budget ``B`` (planning units), find the simple path
``P = (start, ..., goal)`` with total edge length ``<= B`` that minimises

    f(P) = sum_j w_j (K_TT - K_TP (K_PP + s_eps^2 I)^-1 K_PT)_jj,

the (weighted) trace of the GP posterior covariance at the test points ``T``
(m, 2) with one noisy measurement at every vertex of the path (start and goal
included); weights ``w`` (m,) default to ones. This is the graph stage of
Iskandar et al., following Dutta et al.

Solvers, all returning a :class:`GraphPathResult` with a certified gap:

* :func:`branch_and_bound` -- exact branch-and-bound over simple paths (pure
  numpy/scipy). The default ``search="anytime"``: a beam search with
  shortest-path rollouts (:func:`rollout_path`) and local moves
  (:func:`improve_path`) gives a good incumbent within seconds, then a
  depth-first search improves or proves it; the smallest open bound is a
  certified lower bound, so on its time limit (or node limit) the incumbent is
  returned with that gap. ``search="best_first"`` expands lowest bound first after the same
  incumbent; ``search="depth_first"`` is the plain depth-first search from the
  shortest path (kept for comparison).
* :func:`pipeline.planning.graph_miqp.solve_miqp` -- the mixed-integer formulation of
  Dutta et al. in cvxpy + SCIP, certified by SCIP's dual bound.
* :func:`brute_force` enumerates every simple path (for tests).

:func:`solve_graph_stage` snaps start/goal points to graph vertices and calls
one of them. Every input problem is reported as a
:class:`~pipeline.core.graph.GraphError`. The module is pure: no I/O, no global
state; the search is deterministic when it does not hit its time limit (a node limit,
``node_limit``, stops it at the same place on any machine).
"""
from __future__ import annotations

import heapq
import math
import time
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.sparse as sp
from scipy.linalg import eigh, lapack
from scipy.sparse.csgraph import dijkstra

from ..core.gp import posterior_trace
from ..core.graph import (Graph, GraphError, adjacency, check_graph, check_vertex, neighbours, path_length,
                          round_trip_graph, route_distance, shortest_path, snap_to_vertex)

__all__ = [
    "GraphPathResult",
    "GraphProblem",
    "TraceOracle",
    "setup_problem",
    "root_bound",
    "min_incident_lengths",
    "max_new_vertices",
    "relative_gap",
    "trivial_result",
    "rollout_path",
    "improve_path",
    "branch_and_bound",
    "brute_force",
    "solve_graph_stage",
    "GRAPH_METHODS",
    "BUDGET_RTOL",
    "PRUNE_RTOL",
]

#: Relative slack on the budget: a path of length ``L`` is feasible iff
#: ``L <= B + BUDGET_RTOL * max(1, B)`` (absorbs summation round-off only).
BUDGET_RTOL = 1e-9

#: Branch-and-bound prunes a node when ``bound >= incumbent * (1 - PRUNE_RTOL)``,
#: i.e. its "optimal" result is optimal to this relative accuracy.
PRUNE_RTOL = 1e-10

#: ``search`` of :func:`branch_and_bound` -> the result's ``solver`` name.
SEARCHES = {"anytime": "bnb", "best_first": "bnb-best-first", "depth_first": "bnb-dfs"}

#: Nodes use the spectral bound (:meth:`TraceOracle.bound`) when a completion can visit
#: fewer than this fraction of the vertices still reachable, else the cheaper set bound.
SPECTRAL_FRACTION = 0.75

#: Partial paths kept per step of the incumbent's beam search.
BEAM_WIDTH = 4
#: Best-first search: a shortest-path rollout from every this many popped nodes.
ROLLOUT_EVERY = 8
#: Best-first search: open nodes kept at most (memory: about 1 kB each); on reaching it
#: the search stops with its certified gap (status ``memory_limit``).
MAX_OPEN_NODES = 400_000


@dataclass(frozen=True)
class GraphPathResult:
    """Result of a graph-stage solver.

    Attributes
    ----------
    path : list[int]
        Vertex indices from start to goal (a simple path).
    objective : float
        Weighted posterior-covariance trace at the test points with measurements at
        every vertex of ``path`` (field units squared), computed with
        :func:`pipeline.core.gp.posterior_trace`.
    length : float
        Total edge length of ``path`` (planning units).
    optimal : bool
        True when the solver proved ``path`` globally optimal.
    gap : float
        Certified relative optimality gap ``(objective - lower_bound) / objective``;
        0 when proven optimal.
    solver : str
        ``"bnb"``, ``"bnb-dfs"``, ``"miqp-scip"`` or ``"brute-force"``.
    status : str
        Solver status (``"optimal"``, ``"time_limit"``, ``"node_limit"``, ``"memory_limit"``,
        SCIP's status...).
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


# --------------------------------------------------------------------------- problem setup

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


def _check_weights(weights, m: int) -> np.ndarray | None:
    if weights is None:
        return None
    w = np.asarray(weights, dtype=float).reshape(-1)
    if w.shape[0] != m or not np.all(np.isfinite(w)) or np.any(w <= 0):
        raise GraphError(f"test weights must be {m} finite numbers > 0, got shape {w.shape}")
    return w


@dataclass
class GraphProblem:
    """Validated data shared by the solvers."""

    vertices: np.ndarray          # (n, 2)
    test_points: np.ndarray       # (m, 2)
    weights: np.ndarray | None    # (m,) or None (all ones)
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

    @property
    def slack(self) -> float:
        return _budget_slack(self.budget)

    def objective(self, path: list[int]) -> float:
        """The objective of ``path`` by the evaluator's own function."""
        return posterior_trace(self.kernel, self.vertices[np.asarray(path, dtype=int)], self.test_points,
                               self.weights)


def setup_problem(graph, kernel, test_points, start, goal, budget, weights=None) -> GraphProblem:
    """Validate inputs and raise :class:`~pipeline.core.graph.GraphError` if no path fits the budget."""
    v, _, _ = check_graph(graph)
    start = check_vertex(graph, start, "start")
    goal = check_vertex(graph, goal, "goal")
    budget = _check_budget(budget)
    t = _check_points(test_points)
    w = _check_weights(weights, len(t))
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
    return GraphProblem(v, t, w, start, goal, budget, adj, dist, kernel)


def _diag_kernel(kernel, t: np.ndarray, chunk: int = 512) -> np.ndarray:
    """Prior variances diag K(t, t) (m,) without forming the full m x m matrix."""
    out = np.empty(t.shape[0])
    for lo in range(0, t.shape[0], chunk):
        blk = t[lo:lo + chunk]
        out[lo:lo + chunk] = np.diag(kernel(blk, blk))
    return out


class TraceOracle:
    """Weighted posterior trace of arbitrary vertex subsets, cached by bitmask.

    Precomputes ``C = K_VV + s_eps^2 I`` (n, n) and ``G = K_VT diag(w) K_TV`` (n, n), so
    ``f(S) = sum_j w_j v_j - Tr(C_SS^-1 G_SS)`` costs ``O(|S|^3)``, independent of m.
    """

    def __init__(self, prob: GraphProblem):
        kvt = prob.kernel(prob.vertices, prob.test_points)
        w = np.ones(len(prob.test_points)) if prob.weights is None else prob.weights
        self.C = prob.kernel(prob.vertices, prob.vertices) + prob.kernel.noise_variance * np.eye(prob.n)
        self.G = (kvt * w) @ kvt.T
        self.prior = float(_diag_kernel(prob.kernel, prob.test_points) @ w)
        self.cache: dict[int, float] = {}
        self.spectra: dict[int, np.ndarray] = {}
        self.misses = 0
        self.eig_misses = 0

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

    def bound(self, mask: int, members: np.ndarray, k: int) -> float:
        """Lower bound on the trace of every subset of the set ``members`` with at most ``k``
        vertices: ``prior - (sum of the k largest eigenvalues of C_SS^-1 G_SS)``.

        The explained covariance ``A = W^1/2 K_TS' C_S'S'^-1 K_S'T W^1/2`` of a subset
        ``S'`` has rank ``<= |S'|`` and ``A <= M_S`` (Loewner order: more measurements explain
        more), so ``tr A <= sum_{i <= k} lambda_i(M_S)`` (Weyl), and the nonzero eigenvalues
        of ``M_S`` are those of ``C_SS^-1 G_SS``. With ``k >= |S|`` this is the trace of
        ``S`` itself. Spectra are cached by bitmask.
        """
        csum = self.spectra.get(mask)
        if csum is None:
            idx = members.nonzero()[0]
            c_ss = self.C.take(idx, 0).take(idx, 1)
            g_ss = self.G.take(idx, 0).take(idx, 1)
            lam = eigh(g_ss, c_ss, eigvals_only=True, check_finite=False)
            csum = np.cumsum(np.maximum(lam[::-1], 0.0))
            self.spectra[mask] = csum
            self.eig_misses += 1
        if k >= len(csum):
            return self.trace(mask, members)
        # a relative margin far above the eigensolver's round-off keeps the bound safe
        return self.prior - float(csum[max(k, 1) - 1]) * (1.0 + 1e-9)

    def path_trace(self, path, n: int) -> float:
        """Trace with measurements at the vertices of ``path`` (a sequence of indices)."""
        members = np.zeros(n, dtype=bool)
        members[list(path)] = True
        return self.trace(_mask(members), members)


def _mask(members: np.ndarray) -> int:
    """Python-int bitmask of a boolean membership vector (any n)."""
    return int.from_bytes(np.packbits(members, bitorder="little").tobytes(), "little")


def trivial_result(prob: GraphProblem, solver: str, t0: float) -> GraphPathResult:
    """start == goal: the one-vertex path of length 0 is the only simple path."""
    return GraphPathResult(
        path=[prob.start], objective=prob.objective([prob.start]), length=0.0, optimal=True,
        gap=0.0, solver=solver, status="optimal", stats={"trivial": True},
        runtime_s=time.perf_counter() - t0,
    )


def min_incident_lengths(prob: GraphProblem) -> np.ndarray:
    """Shortest edge length at each vertex (n,); inf for an isolated vertex."""
    adj = prob.adj.tocsr()
    out = np.full(prob.n, np.inf)
    for i in range(prob.n):
        row = adj.data[adj.indptr[i]:adj.indptr[i + 1]]
        if len(row):
            out[i] = row.min()
    return out


def max_new_vertices(min_edge: np.ndarray, candidates: np.ndarray, remaining: float) -> int:
    """At most how many vertices of ``candidates`` (bool (n,)) a simple path of length
    ``<= remaining`` can add: each is entered by its own edge, at least its shortest one
    (``min_edge``), so the count is the longest prefix of their sorted shortest edges that
    fits into ``remaining``."""
    e = np.sort(min_edge[candidates])
    return int(np.searchsorted(np.cumsum(e), remaining, side="right"))


def root_bound(prob: GraphProblem, oracle: TraceOracle, min_edge: np.ndarray | None = None) -> float:
    """Lower bound on every feasible path: the vertices on some start-goal walk <= B, of which
    a path visits at most ``1 + max_new_vertices`` (:meth:`TraceOracle.bound`)."""
    members = prob.dist[prob.start] + prob.dist_goal <= prob.budget + prob.slack
    members[prob.start] = True
    if min_edge is None:
        min_edge = min_incident_lengths(prob)
    others = members.copy()
    others[prob.start] = False
    k = 1 + max_new_vertices(min_edge, others, prob.budget + prob.slack)
    return oracle.bound(_mask(members), members, k)


def relative_gap(objective: float, lower: float) -> float:
    """``(objective - lower) / objective``, at least 0."""
    return max(0.0, (objective - lower) / max(abs(objective), 1e-300))


# --------------------------------------------------------------------------- incumbent: beam search

class _Completer:
    """Shortest completions to the goal that avoid a partial path's vertices."""

    def __init__(self, prob: GraphProblem):
        self.prob = prob
        adj = prob.adj.tocsr()
        self.indptr, self.indices, self.data = adj.indptr, adj.indices, adj.data
        self.rows = np.repeat(np.arange(prob.n), np.diff(adj.indptr))

    def complete(self, path: tuple, used: float) -> tuple | None:
        """The path extended by a shortest path from its end to the goal through vertices not
        on it, or None when there is none within the budget."""
        prob = self.prob
        cur = path[-1]
        if cur == prob.goal:
            return path
        remaining = prob.budget + prob.slack - used
        if prob.dist[cur, prob.goal] > remaining:
            return None
        blocked = np.zeros(prob.n, dtype=bool)
        blocked[list(path[:-1])] = True
        data = np.where(blocked[self.rows] | blocked[self.indices], np.inf, self.data)
        sub = sp.csr_matrix((data, self.indices, self.indptr), shape=(prob.n, prob.n))
        dist, pred = dijkstra(sub, directed=True, indices=cur, return_predecessors=True, limit=remaining)
        if not np.isfinite(dist[prob.goal]):
            return None
        tail = [prob.goal]
        while tail[-1] != cur:
            tail.append(int(pred[tail[-1]]))
        return path + tuple(tail[-2::-1])


def improve_path(prob: GraphProblem, oracle: TraceOracle, path: list[int], value: float,
                 deadline: float | None = None) -> tuple[list[int], float, int]:
    """Hill-climb on a feasible path by local moves until none improves the trace.

    Moves on consecutive vertices ``a, x, b`` of the path: *insert* a vertex ``y``
    adjacent to both ends of an edge ``a -> b`` (``a -> y -> b``), *remove* ``x`` when
    ``a -> b`` is an edge, and *replace* ``x`` by such a ``y``; every move keeps the
    path simple and within the budget. Best improvement per sweep. Returns
    ``(path, trace, moves applied)``.
    """
    w_adj: dict[tuple[int, int], float] = {}
    nb = neighbours(prob.adj)
    nset = [set(j for j, _ in row) for row in nb]
    for i, row in enumerate(nb):
        for j, d in row:
            w_adj[(i, j)] = d
    limit = prob.budget + prob.slack
    moves = 0
    path = list(path)
    length = sum(w_adj[(a, b)] for a, b in zip(path[:-1], path[1:]))
    while True:
        on = set(path)
        best = None
        for k in range(len(path) - 1):
            a, b = path[k], path[k + 1]
            for y in nset[a] & nset[b]:         # insert a -> y -> b
                if y in on:
                    continue
                new_len = length - w_adj[(a, b)] + w_adj[(a, y)] + w_adj[(y, b)]
                if new_len <= limit:
                    cand = path[:k + 1] + [y] + path[k + 1:]
                    best = _better(oracle, prob, cand, new_len, best, value)
            if k + 2 < len(path):
                x, c = b, path[k + 2]
                if c in nset[a]:                # remove a -> x -> c  =>  a -> c
                    new_len = length - w_adj[(a, x)] - w_adj[(x, c)] + w_adj[(a, c)]
                    cand = path[:k + 1] + path[k + 2:]
                    best = _better(oracle, prob, cand, new_len, best, value)
                for y in nset[a] & nset[c]:     # replace x by y
                    if y in on:
                        continue
                    new_len = length - w_adj[(a, x)] - w_adj[(x, c)] + w_adj[(a, y)] + w_adj[(y, c)]
                    if new_len <= limit:
                        cand = path[:k + 1] + [y] + path[k + 2:]
                        best = _better(oracle, prob, cand, new_len, best, value)
            if deadline is not None and time.perf_counter() > deadline:
                break
        if best is None or best[0] >= value * (1.0 - PRUNE_RTOL):
            return path, value, moves
        value, path, length = best
        moves += 1
        if deadline is not None and time.perf_counter() > deadline:
            return path, value, moves


def _better(oracle, prob, cand, new_len, best, value):
    """``(trace, path, length)`` of ``cand`` if it beats ``best`` (and ``value``), else ``best``."""
    val = oracle.path_trace(cand, prob.n)
    if val < (value if best is None else best[0]):
        return (val, cand, new_len)
    return best


def rollout_path(prob: GraphProblem, oracle: TraceOracle, beam_width: int = BEAM_WIDTH,
                 deadline: float | None = None) -> tuple[list[int], float, int]:
    """A good feasible path quickly: beam search with shortest-path rollouts.

    Partial paths grow one edge at a time; each child ``P + w`` is scored by the
    trace of its rollout, ``P + w`` completed by a shortest path to the goal that
    avoids ``P`` (``_Completer``; children without one within the budget are
    dropped), and the ``beam_width`` best distinct children go on. Every rollout is
    a feasible path; the best is returned as ``(path, trace, rollouts)``. The
    shortest path is the first candidate. Stops early at ``deadline``
    (``time.perf_counter()``).
    """
    comp = _Completer(prob)
    nbrs = neighbours(prob.adj)
    s, g = prob.start, prob.goal
    best = comp.complete((s,), 0.0)
    best_val = oracle.path_trace(best, prob.n)
    beam = [((s,), 0.0)]
    rollouts = 1
    while beam:
        cands: dict[tuple[int, int], tuple[float, tuple, float]] = {}
        for path, used in beam:
            on = set(path)
            for w, d in nbrs[path[-1]]:
                if w in on or used + d + prob.dist_goal[w] > prob.budget + prob.slack:
                    continue
                if deadline is not None and time.perf_counter() > deadline:
                    return list(best), best_val, rollouts
                child = path + (w,)
                full = comp.complete(child, used + d)
                if full is None:
                    continue
                rollouts += 1
                val = oracle.path_trace(full, prob.n)
                if val < best_val:
                    best, best_val = full, val
                if w != g:
                    key = (w, hash(frozenset(child)))
                    if key not in cands or val < cands[key][0]:
                        cands[key] = (val, child, used + d)
        ranked = sorted(cands.values(), key=lambda c: c[0])[:beam_width]
        beam = [(p, u) for _, p, u in ranked]
    return list(best), best_val, rollouts


# --------------------------------------------------------------------------- branch and bound

def branch_and_bound(
    graph: Graph,
    kernel,
    test_points: np.ndarray,
    start: int,
    goal: int,
    budget: float,
    time_limit: float | None = None,
    *,
    weights=None,
    search: str = "anytime",
    node_limit: int | None = None,
) -> GraphPathResult:
    """Globally optimal simple start-goal path within the budget, by branch-and-bound.

    Parameters
    ----------
    graph : undirected graph, vertices (n, 2), edges (e, 2).
    kernel : GP kernel, callable ``kernel(a (p, 2), b (q, 2)) -> (p, q)`` with
        attribute ``noise_variance`` (e.g. :class:`pipeline.core.gp.SEKernel`).
    test_points : (m, 2) points where the posterior trace is measured.
    start, goal : vertex indices.
    budget : maximum total edge length (planning units).
    time_limit : wall-clock limit in seconds (None: none); on expiry the
        incumbent is returned with ``optimal=False`` and its certified gap.
    node_limit : at most this many explored nodes (None: none), the same way; unlike the
        time limit it stops the search at the same node on any machine (status
        ``node_limit``).
    weights : (m,) positive test-point weights, or None (all ones).
    search : ``"anytime"``: the incumbent of a beam search with shortest-path
        rollouts and local moves (:func:`rollout_path`, :func:`improve_path`), then
        depth-first search; ``"best_first"``: the same incumbent, then lowest bound
        first; ``"depth_first"``: depth-first from the shortest path. Children are
        pushed best bound first.

    Notes
    -----
    A node is a partial path ``(start, ..., c)`` of length ``L``; with remaining
    budget ``r = B - L``:

    * *budget pruning*: a child ``w`` is kept only if
      ``d(c, w) + dist(w, goal) <= r`` (graph shortest-path distances);
    * *bound*: measurements only lower the trace, so the trace with the path's
      vertices plus every vertex ``w`` with ``dist(c, w) + dist(w, goal) <= r``
      (all vertices any completion can visit) is a lower bound on the subtree;
      a child's set lies inside its parent's, so bounds never fall along a path
      and the smallest open bound is a lower bound on the optimum. Bounds are
      cached by vertex-set bitmask and cost O(n^3) on a miss;
    * *dominance*: a partial path with the same end vertex and vertex set as
      one seen before, but no shorter, is pruned (its completions are a subset
      of the earlier one's and have the same objectives).

    The search is exact up to ``PRUNE_RTOL`` relative. ``stats`` holds the node
    counts and bounds; ``gap`` is ``(incumbent - min open bound) / incumbent``.
    Raises :class:`~pipeline.core.graph.GraphError` on invalid input or if no path fits the budget.
    """
    if search not in SEARCHES:
        raise GraphError(f"unknown graph search {search!r}; choose one of {list(SEARCHES)}")
    t0 = time.perf_counter()
    prob = setup_problem(graph, kernel, test_points, start, goal, budget, weights)
    solver = SEARCHES[search]
    if prob.start == prob.goal:
        return trivial_result(prob, solver, t0)
    deadline = math.inf if time_limit is None else t0 + max(0.0, float(time_limit))
    oracle = TraceOracle(prob)
    root = root_bound(prob, oracle)
    max_nodes = math.inf if node_limit is None else int(node_limit)
    if search == "best_first":
        out = _best_first(prob, oracle, root, deadline, max_nodes)
    else:
        out = _depth_first(prob, oracle, root, deadline, max_nodes, warm=search == "anytime")
    inc_path, incumbent, lower, status, counts = out
    lower = min(max(lower, root), incumbent)
    optimal = status == "optimal" or lower >= incumbent * (1.0 - PRUNE_RTOL)
    gap = 0.0 if optimal else relative_gap(incumbent, lower)
    stats = dict(counts)
    stats.update(
        root_bound=float(root), lower_bound=float(lower), incumbent_trace=float(incumbent),
        trace_evaluations=oracle.misses, spectra=oracle.eig_misses, cache_size=len(oracle.cache),
        n_vertices=prob.n, n_edges=int(prob.adj.nnz // 2), budget=prob.budget,
        shortest_distance=float(prob.dist[prob.start, prob.goal]), search=search,
    )
    return GraphPathResult(
        path=[int(i) for i in inc_path], objective=prob.objective(inc_path),
        length=path_length(prob.adj, inc_path), optimal=optimal, gap=float(gap), solver=solver,
        status="optimal" if optimal else status, stats=stats,
        runtime_s=time.perf_counter() - t0,
    )


class _Expander:
    """Children of a search node with budget, dominance and bound pruning (shared by both searches)."""

    def __init__(self, prob: GraphProblem, oracle: TraceOracle, counts: dict):
        self.prob, self.oracle, self.counts = prob, oracle, counts
        self.nbrs = neighbours(prob.adj)
        # via[w, x] = dist(w, x) + dist(x, goal): x is still visitable from w iff via <= remaining
        self.via = prob.dist + prob.dist_goal[None, :]
        self.seen: dict[tuple[int, int], float] = {}
        self.seen_cap = 5_000_000
        self.min_edge = min_incident_lengths(prob)

    def children(self, path: tuple, mask: int, used: float, incumbent: float):
        """Yield ``("leaf", value, path)`` for paths reaching the goal and
        ``("node", bound, path, mask, used)`` for open children under ``incumbent``."""
        prob, counts = self.prob, self.counts
        remaining = prob.budget - used
        cut = incumbent * (1.0 - PRUNE_RTOL)
        for w, d in self.nbrs[path[-1]]:
            if (mask >> w) & 1:
                continue
            if d + prob.dist_goal[w] > remaining + prob.slack:
                counts["pruned_budget"] += 1
                continue
            new_mask = mask | (1 << w)
            new_used = used + d
            if w == prob.goal:
                counts["leaves"] += 1
                members = np.zeros(prob.n, dtype=bool)
                members[list(path)] = True
                members[w] = True
                yield ("leaf", self.oracle.trace(new_mask, members), path + (w,))
                continue
            key = (w, new_mask)
            prev = self.seen.get(key)
            if prev is not None and prev <= new_used + prob.slack:
                counts["pruned_dominance"] += 1
                continue
            if prev is not None or len(self.seen) < self.seen_cap:
                self.seen[key] = new_used
            members = self.via[w] <= (remaining - d) + prob.slack
            members[list(path)] = True
            members[w] = True
            fresh = members.copy()
            fresh[list(path)] = False
            fresh[w] = False
            k = len(path) + 1 + max_new_vertices(self.min_edge, fresh, remaining - d + prob.slack)
            if k < SPECTRAL_FRACTION * members.sum():
                b = self.oracle.bound(_mask(members), members, k)
            else:                                # the cardinality barely cuts: the cheaper set bound
                b = self.oracle.trace(_mask(members), members)
            if b >= cut:
                counts["pruned_bound"] += 1
                continue
            yield ("node", b, path + (w,), new_mask, new_used)


def _new_counts() -> dict:
    return dict(explored=0, pruned_bound=0, pruned_budget=0, pruned_dominance=0, leaves=0,
                incumbent_updates=0, rollouts=0, max_open=0)


def _best_first(prob, oracle, root, deadline, max_nodes=math.inf):
    """Beam-search incumbent, then lowest-bound-first expansion with periodic rollouts."""
    counts = _new_counts()
    inc_path, incumbent = _heuristic(prob, oracle, deadline, counts)
    comp = _Completer(prob)
    exp = _Expander(prob, oracle, counts)
    s = prob.start
    heap = [(root, 0, (s,), 1 << s, 0.0)]
    tie = 1
    lower, status = root, "optimal"
    while heap:
        if time.perf_counter() > deadline:
            status = "time_limit"
            break
        if counts["explored"] >= max_nodes:
            status = "node_limit"
            break
        if len(heap) > MAX_OPEN_NODES:
            status = "memory_limit"
            break
        bound, _, path, mask, used = heap[0]
        lower = bound
        if bound >= incumbent * (1.0 - PRUNE_RTOL):
            lower = incumbent
            heap = []
            break
        heapq.heappop(heap)
        counts["explored"] += 1
        if counts["explored"] % ROLLOUT_EVERY == 0:
            full = comp.complete(path, used)
            if full is not None:
                counts["rollouts"] += 1
                val = oracle.path_trace(full, prob.n)
                if val < incumbent * (1.0 - PRUNE_RTOL):
                    inc_path, incumbent = list(full), val
                    counts["incumbent_updates"] += 1
        for kind, val, child, *rest in exp.children(path, mask, used, incumbent):
            if kind == "leaf":
                if val < incumbent * (1.0 - PRUNE_RTOL):
                    inc_path, incumbent = list(child), val
                    counts["incumbent_updates"] += 1
                continue
            heapq.heappush(heap, (val, tie, child, rest[0], rest[1]))
            tie += 1
        counts["max_open"] = max(counts["max_open"], len(heap))
    if not heap:
        status, lower = "optimal", incumbent
    counts["open_nodes"] = len(heap)
    return inc_path, incumbent, lower, status, counts


def _heuristic(prob, oracle, deadline, counts):
    """Incumbent of the anytime searches: beam search with rollouts, then local moves."""
    t_h = time.perf_counter()
    inc_path, incumbent, n_roll = rollout_path(prob, oracle, deadline=deadline)
    counts["rollout_trace"] = float(incumbent)
    inc_path, incumbent, n_moves = improve_path(prob, oracle, inc_path, incumbent, deadline)
    counts.update(rollouts=n_roll, local_moves=n_moves, heuristic_s=round(time.perf_counter() - t_h, 4),
                  heuristic_trace=float(incumbent))
    return inc_path, incumbent


def _depth_first(prob, oracle, root, deadline, max_nodes=math.inf, warm: bool = False):
    """Depth-first search, children pushed best bound first; the incumbent starts as the
    shortest path, or with ``warm`` as the beam-search one (:func:`_heuristic`)."""
    counts = _new_counts()
    exp = _Expander(prob, oracle, counts)
    s, g = prob.start, prob.goal
    if warm:
        inc_path, incumbent = _heuristic(prob, oracle, deadline, counts)
    else:
        inc_path = shortest_path(Graph(prob.vertices, _edges(prob.adj)), s, g)
        incumbent = oracle.path_trace(inc_path, prob.n)
    stack = [(root, (s,), 1 << s, 0.0)]
    status = "optimal"
    while stack:
        if time.perf_counter() > deadline:
            status = "time_limit"
            break
        if counts["explored"] >= max_nodes:
            status = "node_limit"
            break
        bound, path, mask, used = stack.pop()
        if bound >= incumbent * (1.0 - PRUNE_RTOL):
            counts["pruned_bound"] += 1
            continue
        counts["explored"] += 1
        children = []
        for kind, val, child, *rest in exp.children(path, mask, used, incumbent):
            if kind == "leaf":
                if val < incumbent * (1.0 - PRUNE_RTOL):
                    incumbent, inc_path = val, list(child)
                    counts["incumbent_updates"] += 1
                continue
            children.append((val, child, rest[0], rest[1]))
        children.sort(key=lambda c: -c[0])   # best (lowest) bound popped first
        stack.extend(children)
        counts["max_open"] = max(counts["max_open"], len(stack))
    open_bounds = [b for b, *_ in stack if b < incumbent * (1.0 - PRUNE_RTOL)]
    lower = min(open_bounds) if status != "optimal" and open_bounds else incumbent
    counts["open_nodes"] = len(open_bounds) if status != "optimal" else 0
    return inc_path, incumbent, lower, status, counts


def _edges(adj: sp.csr_array) -> np.ndarray:
    coo = sp.triu(adj).tocoo()
    return np.column_stack([coo.row, coo.col]).astype(int)


# --------------------------------------------------------------------------- brute force

def brute_force(
    graph: Graph,
    kernel,
    test_points: np.ndarray,
    start: int,
    goal: int,
    budget: float,
    *,
    weights=None,
) -> GraphPathResult:
    """Optimum by enumerating every simple start-goal path of length <= ``budget``.

    Exponential; meant for small test graphs. The only pruning is on the
    length already used (edge lengths are non-negative). Each path is scored
    with :func:`pipeline.core.gp.posterior_trace`. ``stats`` holds ``n_paths``
    (feasible paths), ``optimal_paths`` (all paths within 1e-9 relative of the
    best) and ``runner_up`` (best objective of a path with a different vertex
    set, or None).
    """
    t0 = time.perf_counter()
    prob = setup_problem(graph, kernel, test_points, start, goal, budget, weights)
    if prob.start == prob.goal:
        return trivial_result(prob, "brute-force", t0)
    limit = prob.budget + prob.slack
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


# --------------------------------------------------------------------------- entry point

#: ``graph.method`` values: the anytime branch-and-bound (beam-search incumbent, then depth
#: first), the plain depth-first one, and the SCIP MIQP.
GRAPH_METHODS = ("bnb", "bnb_dfs", "miqp")


def solve_graph_stage(
    graph: Graph,
    kernel,
    test_points: np.ndarray,
    start_point: np.ndarray,
    goal_point: np.ndarray,
    budget: float,
    *,
    method: str,
    time_limit: float | None,
    snap_tol: float,
    weights=None,
    node_limit: int | None = None,
) -> GraphPathResult:
    """Snap start/goal points (2,) to graph vertices and solve stage (i).

    ``method`` is one of :data:`GRAPH_METHODS`: ``"bnb"`` (:func:`branch_and_bound`,
    anytime), ``"bnb_dfs"`` (depth first from the shortest path) or ``"miqp"``
    (:func:`pipeline.planning.graph_miqp.solve_miqp`). When both points snap to one
    vertex (a round trip) the answer is the best closed route from it back to it
    (``stats["round_trip"]``), never the zero-length path.
    ``node_limit`` (None: none) caps the search's nodes (explored nodes of the
    branch-and-bound, SCIP's nodes for the MIQP) beside ``time_limit`` (s). Raises
    :class:`~pipeline.core.graph.GraphError` if a point has no vertex within ``snap_tol``,
    the method is unknown, or no path fits the budget.
    """
    if method not in GRAPH_METHODS:
        raise GraphError(f"unknown graph method {method!r}; choose one of {sorted(GRAPH_METHODS)}")
    v, _, _ = check_graph(graph)
    try:
        s = snap_to_vertex(v, start_point, snap_tol)
    except GraphError as exc:
        raise GraphError(f"start: {exc}") from None
    try:
        g = snap_to_vertex(v, goal_point, snap_tol)
    except GraphError as exc:
        raise GraphError(f"goal: {exc}") from None
    if s == g:
        return _solve_round_trip(graph, kernel, test_points, s, budget, method=method, time_limit=time_limit,
                                 weights=weights, node_limit=node_limit)
    return _solve(graph, kernel, test_points, s, g, budget, method=method, time_limit=time_limit, weights=weights,
                  node_limit=node_limit)


def _solve(graph, kernel, test_points, s: int, g: int, budget: float, *, method: str, time_limit, weights,
           node_limit=None):
    """Stage (i) between vertices ``s`` and ``g`` by ``method``."""
    if method == "miqp":
        from .graph_miqp import solve_miqp

        return solve_miqp(graph, kernel, test_points, s, g, budget, time_limit=time_limit, weights=weights,
                          node_limit=node_limit)
    search = "anytime" if method == "bnb" else "depth_first"
    return branch_and_bound(graph, kernel, test_points, s, g, budget, time_limit=time_limit, weights=weights,
                            search=search, node_limit=node_limit)


def _solve_round_trip(graph, kernel, test_points, s: int, budget: float, *, method: str, time_limit, weights,
                      node_limit=None):
    """Start and goal on one vertex ``s``: the best closed route from ``s`` back to ``s``.

    Solved as the simple path from ``s`` to its twin on
    :func:`~pipeline.core.graph.round_trip_graph` (a simple cycle through ``s``, or out and
    back along one edge); the twin's index is mapped back to ``s``. The start and goal
    measurement are then two samples at one point, as on any closed route.
    """
    twin = int(np.asarray(graph.vertices).shape[0])
    if not math.isfinite(route_distance(graph, s, s)):
        raise GraphError(f"round trip: the start and goal vertex {s} has no edge, so no route leaves it")
    try:
        res = _solve(round_trip_graph(graph, s), kernel, test_points, s, twin, budget, method=method,
                     time_limit=time_limit, weights=weights, node_limit=node_limit)
    except GraphError as exc:
        raise GraphError(f"round trip from vertex {s}: {exc}".replace(f"vertex {twin}", f"vertex {s} (return)")) from None
    return replace(res, path=[s if i == twin else int(i) for i in res.path], stats=dict(res.stats, round_trip=True))
