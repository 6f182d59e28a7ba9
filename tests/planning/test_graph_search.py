"""Tests for the graph stage (pipeline.planning.graph_search): exactness against enumeration,
the SCIP MIQP model, infeasibility, snapping and time limits."""
from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.core.evaluation import LENGTH_RTOL
from pipeline.core.gp import SEKernel, posterior_trace
from pipeline.core.graph import GraphError, delaunay_graph, shortest_path_lengths, snap_to_vertex
from pipeline.core.graph import route_distance, shortest_path
from pipeline.planning.graph_miqp import solve_miqp
from pipeline.planning.graph_search import GraphPathResult, branch_and_bound, brute_force, solve_graph_stage
from pipeline.core.graph import Graph


#: solve_graph_stage's limits as graph_stage passes them from params (no time limit here)
STAGE = {"time_limit": None, "snap_tol": 1e-6}


# --------------------------------------------------------------------------- instance generators

def random_geometric_graph(n: int, rng: np.random.Generator, radius: float = 0.55) -> Graph:
    """Connected random geometric graph: uniform points in [0, 1]^2, edges within ``radius``.

    Connectivity is ensured by adding the edges of a Euclidean minimum spanning tree.
    """
    from scipy.sparse.csgraph import minimum_spanning_tree

    v = rng.random((n, 2))
    d = np.linalg.norm(v[:, None] - v[None], axis=2)
    edges = {(i, j) for i in range(n) for j in range(i + 1, n) if d[i, j] <= radius}
    mst = minimum_spanning_tree(d).tocoo()
    edges |= {(min(i, j), max(i, j)) for i, j in zip(mst.row.tolist(), mst.col.tolist())}
    return Graph(v, np.array(sorted(edges), dtype=int))


def simple_path_lengths(graph: Graph, s: int, t: int) -> list[float]:
    """Lengths of all simple s-t paths (small graphs only)."""
    n = len(graph.vertices)
    adj = [[] for _ in range(n)]
    for (i, j), d in zip(graph.edges.tolist(), graph.lengths.tolist()):
        adj[i].append((j, d))
        adj[j].append((i, d))
    out = []

    def rec(cur, on, used):
        if cur == t:
            out.append(used)
            return
        for w, d in adj[cur]:
            if w not in on:
                on.add(w)
                rec(w, on, used + d)
                on.discard(w)

    rec(s, {s}, 0.0)
    return out


def random_instance(seed: int):
    """Random small instance with a binding budget; returns (graph, kernel, T, s, g, B)."""
    rng = np.random.default_rng(seed)
    while True:
        n = int(rng.integers(6, 10))
        graph = random_geometric_graph(n, rng)
        s, g = (int(i) for i in rng.choice(n, size=2, replace=False))
        lengths = simple_path_lengths(graph, s, g)
        lo, hi = min(lengths), max(lengths)
        if hi > lo * 1.05:
            break
    budget = lo + rng.uniform(0.15, 0.85) * (hi - lo)
    kernel = SEKernel(
        lengthscale=float(rng.uniform(0.1, 0.5)),
        variance=float(rng.uniform(0.5, 2.0)),
        noise_variance=float(rng.uniform(0.01, 0.3)),
    )
    t = rng.random((int(rng.integers(4, 16)), 2))
    return graph, kernel, t, s, g, float(budget)


def assert_valid_path(graph: Graph, res: GraphPathResult, s: int, g: int, budget: float, kernel, t):
    p = res.path
    assert p[0] == s and p[-1] == g
    assert len(set(p)) == len(p), "path must be simple"
    edges = {tuple(sorted(e)) for e in graph.edges.tolist()}
    lengths = dict(zip(map(lambda e: tuple(sorted(e)), graph.edges.tolist()), graph.lengths))
    assert all(tuple(sorted((a, b))) in edges for a, b in zip(p[:-1], p[1:]))
    length = sum(lengths[tuple(sorted((a, b)))] for a, b in zip(p[:-1], p[1:]))
    assert res.length == pytest.approx(length, rel=1e-12, abs=1e-12)
    assert res.length <= budget * (1 + LENGTH_RTOL)
    assert res.objective == pytest.approx(posterior_trace(kernel, graph.vertices[p], t), rel=1e-12)
    json.dumps(res.stats)   # the certificate must be JSON-ready


# --------------------------------------------------------------------------- exactness

BNB_SEEDS = list(range(36))


@pytest.mark.parametrize("search", ["anytime", "best_first", "depth_first"])
@pytest.mark.parametrize("seed", BNB_SEEDS)
def test_branch_and_bound_matches_brute_force(seed, search):
    graph, kernel, t, s, g, budget = random_instance(seed)
    assert shortest_path_lengths(graph, s)[g] < budget     # the budget binds from below ...
    bf = brute_force(graph, kernel, t, s, g, budget)
    assert bf.stats["n_paths"] < len(simple_path_lengths(graph, s, g))   # ... and from above
    bb = branch_and_bound(graph, kernel, t, s, g, budget, time_limit=30.0, search=search)
    assert bb.optimal and bb.gap == 0.0 and bb.status == "optimal"
    assert bb.solver == {"anytime": "bnb", "best_first": "bnb-best-first", "depth_first": "bnb-dfs"}[search]
    assert bb.objective == pytest.approx(bf.objective, rel=1e-9)
    assert_valid_path(graph, bb, s, g, budget, kernel, t)
    assert bb.path in bf.stats["optimal_paths"]
    if len(bf.stats["optimal_paths"]) == 1:
        assert bb.path == bf.path
    st_ = bb.stats
    if search == "depth_first":
        # the search starts from the shortest path: it reports an improvement exactly when it found
        # a better path, and an improvement needs an explored node and a scored leaf
        improved = bb.path != shortest_path(graph, s, g)
        assert (st_["incumbent_updates"] > 0) == improved
        if improved:
            assert st_["explored"] >= 1 and st_["leaves"] >= st_["incumbent_updates"] >= 1
    else:
        # the search starts from the heuristic's path and reports an update exactly when it beat it
        assert (st_["incumbent_updates"] > 0) == (bb.objective < st_["heuristic_trace"] * (1 - 1e-12))
        assert st_["explored"] >= 1 or st_["root_bound"] == pytest.approx(bb.objective, rel=1e-9)
    assert st_["leaves"] <= len(simple_path_lengths(graph, s, g))
    assert st_["lower_bound"] == pytest.approx(bb.objective, rel=1e-9)
    assert st_["root_bound"] <= bb.objective * (1 + 1e-12)


@pytest.mark.parametrize("seed", [0, 3, 7, 11, 19])
def test_miqp_matches_brute_force(seed):
    graph, kernel, t, s, g, budget = random_instance(seed)
    bf = brute_force(graph, kernel, t, s, g, budget)
    mq = solve_miqp(graph, kernel, t, s, g, budget, time_limit=60.0)
    assert mq.solver == "miqp-scip"
    assert mq.status == "optimal" and mq.optimal and mq.gap == 0.0
    assert mq.objective == pytest.approx(bf.objective, rel=1e-5)
    assert_valid_path(graph, mq, s, g, budget, kernel, t)
    # SCIP's bounds (plus the constant sum_j v_j) bracket the true optimum
    assert mq.stats["scip_dual_bound"] <= bf.objective * (1 + 1e-5)
    assert mq.stats["scip_primal_bound"] == pytest.approx(bf.objective, rel=1e-5)


def test_start_equals_goal_is_the_single_vertex_path():
    """The solvers' contract on vertex indices: the one simple path from s to s."""
    graph, kernel, t, s, _, budget = random_instance(1)
    for solver in (branch_and_bound, brute_force, solve_miqp):
        res = solver(graph, kernel, t, s, s, budget)
        assert res.path == [s] and res.length == 0.0 and res.optimal


def closed_routes(graph: Graph, s: int, budget: float) -> list[tuple[list[int], float]]:
    """Every closed route from s within budget that visits no vertex twice except s at its
    ends: simple cycles through s and out-and-back along one edge (enumerated here,
    without the twin-vertex construction)."""
    n = len(graph.vertices)
    adj = [[] for _ in range(n)]
    for (i, j), d in zip(graph.edges.tolist(), graph.lengths.tolist()):
        if i != j:
            adj[i].append((j, d))
            adj[j].append((i, d))
    out = [([s, w, s], 2 * d) for w, d in adj[s] if 2 * d <= budget]

    def rec(path, used):
        for w, d in adj[path[-1]]:
            if w == s and len(path) >= 3 and used + d <= budget:
                out.append((path + [s], used + d))
            elif w not in path and used + d <= budget:
                rec(path + [w], used + d)

    rec([s], 0.0)
    return out


@pytest.mark.parametrize("method", ["bnb", "bnb_dfs", "miqp"])
@pytest.mark.parametrize("seed", range(6))
def test_round_trip_is_the_best_closed_route(seed, method):
    """start == goal as points: the graph stage returns the best closed route, not the
    zero-length one; it matches an independent enumeration of closed routes."""
    graph, kernel, t, s, _, _ = random_instance(100 + seed)
    routes = closed_routes(graph, s, np.inf)
    lengths = sorted(r[1] for r in routes)
    assert route_distance(graph, s, s) == pytest.approx(lengths[0], rel=1e-12)
    budget = float(np.quantile(lengths, 0.5))
    best = min(posterior_trace(kernel, graph.vertices[p], t) for p, d in routes if d <= budget)
    res = solve_graph_stage(graph, kernel, t, graph.vertices[s], graph.vertices[s], budget,
                            method=method, time_limit=60.0, snap_tol=1e-9)
    p = res.path
    assert p[0] == p[-1] == s and len(p) >= 3 and res.stats["round_trip"]
    assert len(set(p[1:-1])) == len(p) - 2 and s not in p[1:-1]
    lengths = dict(zip(map(lambda e: tuple(sorted(e)), graph.edges.tolist()), graph.lengths))
    assert res.length == pytest.approx(sum(lengths[tuple(sorted(e))] for e in zip(p[:-1], p[1:])), rel=1e-12)
    assert 0 < res.length <= budget * (1 + LENGTH_RTOL)
    assert res.objective == pytest.approx(posterior_trace(kernel, graph.vertices[p], t), rel=1e-12)
    assert res.objective == pytest.approx(best, rel=1e-5)


def test_round_trip_errors_name_the_start():
    graph = Graph(np.array([[0.0, 0.0], [1.0, 0.0], [5.0, 5.0]]), np.array([[0, 1]]))
    kernel = SEKernel(lengthscale=0.5, variance=1.0, noise_variance=0.1)
    t = np.array([[0.5, 0.5]])
    with pytest.raises(GraphError, match="vertex 2 has no edge"):
        solve_graph_stage(graph, kernel, t, graph.vertices[2], graph.vertices[2], 10.0, method="bnb",
                          time_limit=5.0, snap_tol=1e-9)
    with pytest.raises(GraphError, match=r"round trip from vertex 0: no path within budget 1\b.*2\b"):
        solve_graph_stage(graph, kernel, t, graph.vertices[0], graph.vertices[0], 1.0, method="bnb",
                          time_limit=5.0, snap_tol=1e-9)


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(1000, 10**6), frac=st.floats(0.0, 1.0))
def test_branch_and_bound_returns_valid_paths(seed, frac):
    graph, kernel, t, s, g, _ = random_instance(seed)
    lengths = simple_path_lengths(graph, s, g)
    budget = min(lengths) + frac * (max(lengths) - min(lengths))
    bb = branch_and_bound(graph, kernel, t, s, g, budget)
    assert_valid_path(graph, bb, s, g, budget, kernel, t)
    assert bb.optimal
    # never worse than the shortest path, which is always feasible
    sp = shortest_path(graph, s, g)
    assert bb.objective <= posterior_trace(kernel, graph.vertices[sp], t) * (1 + 1e-9)


# --------------------------------------------------------------------------- infeasibility and input errors

def test_infeasible_budget_raises_graph_error_naming_budget_and_distance():
    graph, kernel, t, s, g, _ = random_instance(2)
    d = float(shortest_path_lengths(graph, s)[g])
    budget = 0.5 * d
    for solver in (branch_and_bound, solve_miqp, brute_force):
        with pytest.raises(GraphError, match="shortest start-goal distance") as exc:
            solver(graph, kernel, t, s, g, budget)
        assert f"budget {budget:.6g}" in str(exc.value) and f"{d:.6g}" in str(exc.value)
    assert issubclass(GraphError, ValueError)


def test_disconnected_goal_raises():
    v = np.array([[0.0, 0.0], [1.0, 0.0], [5.0, 5.0], [6.0, 5.0]])
    graph = Graph(v, np.array([[0, 1], [2, 3]]))
    kernel = SEKernel(1.0, 1.0, 0.1)
    with pytest.raises(GraphError, match="not reachable"):
        branch_and_bound(graph, kernel, v, 0, 3, 100.0)


def test_bad_inputs_raise_graph_error():
    graph, kernel, t, s, g, budget = random_instance(4)
    n = len(graph.vertices)
    with pytest.raises(GraphError, match="out of range"):
        branch_and_bound(graph, kernel, t, n, g, budget)
    with pytest.raises(GraphError, match="budget"):
        branch_and_bound(graph, kernel, t, s, g, float("nan"))
    with pytest.raises(GraphError, match="test_points"):
        branch_and_bound(graph, kernel, np.zeros((0, 2)), s, g, budget)
    with pytest.raises(GraphError, match="unknown graph method"):
        solve_graph_stage(graph, kernel, t, graph.vertices[s], graph.vertices[g], budget, method="lp", **STAGE)


# --------------------------------------------------------------------------- snapping

def test_snap_to_vertex():
    v = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    assert snap_to_vertex(v, np.array([1.0, 1e-9]), 1e-6) == 1
    assert snap_to_vertex(v, np.array([0.0, 1.0]), 0.0) == 2
    with pytest.raises(GraphError, match=r"nearest graph vertex 1 .*snap tolerance"):
        snap_to_vertex(v, np.array([1.1, 0.0]), 1e-6)
    with pytest.raises(GraphError):
        snap_to_vertex(v, np.array([np.nan, 0.0]), 1e-6)
    with pytest.raises(GraphError):
        snap_to_vertex(v, np.array([0.0, 0.0]), -1.0)


def test_solve_graph_stage_snaps_and_reports_which_point_failed():
    graph, kernel, t, s, g, budget = random_instance(5)
    res = solve_graph_stage(graph, kernel, t, graph.vertices[s] + 1e-8, graph.vertices[g], budget, method="bnb", **STAGE)
    ref = branch_and_bound(graph, kernel, t, s, g, budget)
    assert res.path == ref.path and res.objective == ref.objective
    far = graph.vertices[g] + np.array([10.0, 0.0])
    with pytest.raises(GraphError, match="^goal: "):
        solve_graph_stage(graph, kernel, t, graph.vertices[s], far, budget, method="bnb", **STAGE)
    with pytest.raises(GraphError, match="^start: "):
        solve_graph_stage(graph, kernel, t, far, graph.vertices[g], budget, method="miqp", **STAGE)


def test_shortest_path_helpers():
    v = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [1.0, 1.0]])
    graph = Graph(v, np.array([[0, 1], [1, 2], [0, 3], [3, 2]]))
    assert shortest_path(graph, 0, 2) == [0, 1, 2]
    np.testing.assert_allclose(shortest_path_lengths(graph, 0), [0, 1, 2, np.sqrt(2)])


# --------------------------------------------------------------------------- time limits

def _bigger_instance():
    rng = np.random.default_rng(7)
    graph = delaunay_graph(rng.random((30, 2)))
    v = graph.vertices
    s = int(np.argmin(np.linalg.norm(v - [0.0, 0.0], axis=1)))
    g = int(np.argmin(np.linalg.norm(v - [1.0, 1.0], axis=1)))
    g1 = (np.arange(6) + 0.5) / 6
    t = np.stack(np.meshgrid(g1, g1), axis=-1).reshape(-1, 2)
    kernel = SEKernel(0.12, 1.0, 0.05)
    budget = 2.0 * float(shortest_path_lengths(graph, s)[g])
    return graph, kernel, t, s, g, budget


def test_branch_and_bound_time_limit_returns_flagged_incumbent():
    graph, kernel, t, s, g, budget = _bigger_instance()
    res = branch_and_bound(graph, kernel, t, s, g, budget, time_limit=1e-4)
    assert not res.optimal and res.status == "time_limit"
    assert res.gap > 0 and np.isfinite(res.gap)
    assert res.stats["lower_bound"] <= res.objective
    assert res.stats["open_nodes"] >= 1
    assert_valid_path(graph, res, s, g, budget, kernel, t)


@pytest.mark.parametrize("search", ["anytime", "best_first", "depth_first"])
def test_branch_and_bound_node_limit_stops_at_the_same_path_every_time(search):
    """A node limit stops the search after exactly that many explored nodes, with the
    incumbent and a certified gap; unlike a clock, the same path on every run."""
    graph, kernel, t, s, g, budget = _bigger_instance()
    budget *= 0.8                                     # about 700 nodes to the proven optimum
    full = branch_and_bound(graph, kernel, t, s, g, budget, search=search)
    assert full.optimal and full.stats["explored"] > 100
    limit = max(1, full.stats["explored"] // 4)
    runs = [branch_and_bound(graph, kernel, t, s, g, budget, search=search, node_limit=limit) for _ in range(2)]
    for res in runs:
        assert res.status == "node_limit" and not res.optimal
        assert res.stats["explored"] == limit
        assert res.stats["lower_bound"] <= full.objective * (1 + 1e-9) <= res.objective * (1 + 1e-9)
        assert_valid_path(graph, res, s, g, budget, kernel, t)
    assert runs[0].path == runs[1].path and runs[0].gap == runs[1].gap
    loose = branch_and_bound(graph, kernel, t, s, g, budget, search=search, node_limit=full.stats["explored"] + 1)
    assert loose.optimal and loose.objective == pytest.approx(full.objective)


def test_solve_graph_stage_passes_the_node_limit_to_each_method():
    graph, kernel, t, s, g, budget = _bigger_instance()
    v = graph.vertices
    for method in ("bnb", "bnb_dfs"):
        res = solve_graph_stage(graph, kernel, t, v[s], v[g], budget, method=method, time_limit=None,
                                snap_tol=1e-9, node_limit=3)
        assert res.status == "node_limit" and res.stats["explored"] == 3
    res = solve_graph_stage(graph, kernel, t, v[s], v[s], budget, method="bnb", time_limit=None,
                            snap_tol=1e-9, node_limit=2)          # the round trip, too
    assert res.status == "node_limit" and res.stats["round_trip"]


def test_miqp_node_limit_is_scips():
    graph, kernel, t, s, g, budget = random_instance(0)     # SCIP needs 3 nodes to prove it
    res = solve_miqp(graph, kernel, t, s, g, budget, time_limit=60.0, node_limit=1)
    assert res.status == "nodelimit" and res.stats["scip_nodes"] == 1
    assert_valid_path(graph, res, s, g, budget, kernel, t)


def test_miqp_time_limit_returns_flagged_path():
    graph, kernel, t, s, g, budget = _bigger_instance()
    res = solve_miqp(graph, kernel, t, s, g, budget, time_limit=0.5)
    assert not res.optimal and res.gap >= 0 and np.isfinite(res.gap)
    assert_valid_path(graph, res, s, g, budget, kernel, t)
