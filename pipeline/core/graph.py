"""The one straight-line graph type and its shortest paths (pure).

A :class:`Graph` holds ``vertices`` (n, 2) in planning units and undirected
``edges`` (e, 2) as vertex indices. Scenario roadmaps, the Arctic roadmap and
the graph search all use it; :func:`adjacency` is its one sparse form
(edge lengths, parallel edges keep the shortest, self-loops dropped) and
:func:`shortest_path` / :func:`shortest_path_lengths` its one Dijkstra.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components, dijkstra

from .errors import PipelineError

__all__ = ["Graph", "GraphError", "adjacency", "neighbours", "snap_to_vertex", "shortest_path_lengths",
           "shortest_path", "path_length", "components", "delaunay_graph", "check_graph", "check_vertex",
           "round_trip_graph", "route_distance"]


class GraphError(PipelineError, ValueError):
    """Invalid graph-stage input or an infeasible problem; the message says which."""


@dataclass(frozen=True)
class Graph:
    """Undirected straight-line graph: ``vertices`` (n, 2), ``edges`` (e, 2) int indices."""

    vertices: np.ndarray
    edges: np.ndarray

    @property
    def lengths(self) -> np.ndarray:
        """Edge lengths (e,) in planning units."""
        v = self.vertices
        return np.linalg.norm(v[self.edges[:, 0]] - v[self.edges[:, 1]], axis=1)

    def as_dict(self) -> dict:
        return {
            "vertices": [[float(x), float(y)] for x, y in self.vertices],
            "edges": [[int(i), int(j)] for i, j in self.edges],
        }


def check_graph(graph: Graph) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Validated ``(vertices (n, 2), edges (e, 2) int, lengths (e,))``."""
    v = np.asarray(graph.vertices, dtype=float)
    e = np.asarray(graph.edges)
    if v.ndim != 2 or v.shape[1] != 2 or v.shape[0] < 1:
        raise GraphError(f"graph vertices must have shape (n, 2), got {v.shape}")
    if not np.all(np.isfinite(v)):
        raise GraphError("graph vertices contain non-finite values")
    if e.size == 0:
        e = np.zeros((0, 2), dtype=int)
    if e.ndim != 2 or e.shape[1] != 2:
        raise GraphError(f"graph edges must have shape (e, 2), got {e.shape}")
    if not np.issubdtype(e.dtype, np.integer):
        if np.any(e != np.round(e)):
            raise GraphError("graph edges must be integer vertex indices")
        e = e.astype(int)
    if np.any(e < 0) or np.any(e >= v.shape[0]):
        raise GraphError(f"graph edge indices must lie in [0, {v.shape[0] - 1}]")
    lengths = np.linalg.norm(v[e[:, 0]] - v[e[:, 1]], axis=1)
    return v, e, lengths


def adjacency(graph: Graph) -> sp.csr_array:
    """Symmetric (n, n) sparse adjacency with edge lengths; parallel edges keep the shortest.

    Self-loops are dropped (they never lie on a simple path).
    """
    v, e, w = check_graph(graph)
    n = v.shape[0]
    keep = e[:, 0] != e[:, 1]
    e, w = e[keep], w[keep]
    best: dict[tuple[int, int], float] = {}
    for (i, j), d in zip(e.tolist(), w.tolist()):
        key = (min(i, j), max(i, j))
        if d < best.get(key, math.inf):
            best[key] = d
    if not best:
        return sp.csr_array((n, n))
    ij = np.array(list(best.keys()), dtype=int)
    d = np.array(list(best.values()), dtype=float)
    rows = np.concatenate([ij[:, 0], ij[:, 1]])
    cols = np.concatenate([ij[:, 1], ij[:, 0]])
    return sp.csr_array((np.concatenate([d, d]), (rows, cols)), shape=(n, n))


def neighbours(adj: sp.csr_array) -> list[list[tuple[int, float]]]:
    """Per-vertex list of ``(neighbour, edge length)`` from a CSR adjacency."""
    out = []
    for i in range(adj.shape[0]):
        lo, hi = adj.indptr[i], adj.indptr[i + 1]
        out.append(list(zip(adj.indices[lo:hi].tolist(), adj.data[lo:hi].tolist())))
    return out


def check_vertex(graph: Graph, i, name: str) -> int:
    n = np.asarray(graph.vertices).shape[0]
    if isinstance(i, (bool, np.bool_)) or not isinstance(i, (int, np.integer)):
        raise GraphError(f"{name} must be a vertex index (int), got {i!r}")
    if not 0 <= int(i) < n:
        raise GraphError(f"{name} vertex {int(i)} is out of range [0, {n - 1}]")
    return int(i)


def snap_to_vertex(vertices: np.ndarray, point: np.ndarray, tol: float) -> int:
    """Index of the vertex nearest to ``point`` (2,), which must lie within ``tol``.

    Parameters
    ----------
    vertices : (n, 2) vertex coordinates (planning units).
    point : (2,) query point (planning units).
    tol : maximum allowed Euclidean distance (planning units, >= 0).

    Returns the lowest index among the nearest vertices. Raises
    :class:`GraphError` if no vertex lies within ``tol``.
    """
    v = np.asarray(vertices, dtype=float)
    p = np.asarray(point, dtype=float).reshape(-1)
    if v.ndim != 2 or v.shape[1] != 2 or v.shape[0] == 0:
        raise GraphError(f"vertices must have shape (n, 2) with n >= 1, got {v.shape}")
    if p.shape != (2,) or not np.all(np.isfinite(p)):
        raise GraphError(f"point must be a finite (2,) array, got {point!r}")
    if not (tol >= 0 and math.isfinite(tol)):
        raise GraphError(f"snap tolerance must be finite and >= 0, got {tol!r}")
    d = np.hypot(v[:, 0] - p[0], v[:, 1] - p[1])
    i = int(np.argmin(d))
    if d[i] > tol:
        raise GraphError(
            f"point {p.tolist()} is {d[i]:.6g} from the nearest graph vertex {i} "
            f"{v[i].tolist()}, more than the snap tolerance {tol:.3g}"
        )
    return i


def shortest_path_lengths(graph: Graph, source: int) -> np.ndarray:
    """Shortest-path distances (n,) from ``source`` to every vertex (inf if unreachable)."""
    source = check_vertex(graph, source, "source")
    return dijkstra(adjacency(graph), directed=False, indices=source)


def shortest_path(graph: Graph, s: int, t: int) -> list[int]:
    """Vertex indices of a shortest path from ``s`` to ``t`` (inclusive).

    Raises :class:`GraphError` if ``t`` is unreachable from ``s``.
    """
    s = check_vertex(graph, s, "s")
    t = check_vertex(graph, t, "t")
    dist, pred = dijkstra(adjacency(graph), directed=False, indices=s, return_predecessors=True)
    if not np.isfinite(dist[t]):
        raise GraphError(f"vertex {t} is not reachable from vertex {s}")
    path = [t]
    while path[-1] != s:
        path.append(int(pred[path[-1]]))
    return path[::-1]


def round_trip_graph(graph: Graph, s: int) -> Graph:
    """``graph`` with a twin of vertex ``s`` appended (index n), for round trips.

    The twin sits at ``s``'s coordinates and copies ``s``'s edges (self-loops
    dropped), with no edge between ``s`` and its twin. A simple path from ``s``
    to the twin is a closed route from ``s`` back to ``s``: a simple cycle through
    ``s``, or out and back along one edge (``s, v, twin``). Mapping the twin's
    index back to ``s`` gives the route's vertex path.
    """
    v, e, _ = check_graph(graph)
    s = check_vertex(graph, s, "s")
    n = v.shape[0]
    incident = e[(e[:, 0] == s) ^ (e[:, 1] == s)]
    other = np.where(incident[:, 0] == s, incident[:, 1], incident[:, 0])
    twin_edges = np.column_stack([other, np.full(other.shape, n)]).astype(int)
    return Graph(np.vstack([v, v[s]]), np.vstack([e, twin_edges]).astype(int))


def route_distance(graph: Graph, s: int, t: int) -> float:
    """Shortest length of a route from ``s`` to ``t`` on ``graph`` (planning units; inf if none).

    For ``s != t`` the shortest-path distance; for a round trip (``s == t``) the
    shortest closed route that leaves ``s``: out and back along its shortest edge.
    """
    s = check_vertex(graph, s, "s")
    t = check_vertex(graph, t, "t")
    if s != t:
        return float(shortest_path_lengths(graph, s)[t])
    row = adjacency(graph)[[s], :]
    return 2.0 * float(row.data.min()) if row.nnz else math.inf


def delaunay_graph(vertices: np.ndarray) -> Graph:
    """Graph of the Delaunay triangulation of ``vertices`` (n, 2): planar, ~3n edges.

    Edges are the triangles' sides, each once as ``(i, j)`` with ``i < j``, sorted.
    """
    from scipy.spatial import Delaunay

    v = np.asarray(vertices, dtype=float).reshape(-1, 2)
    edges = set()
    for tri in Delaunay(v).simplices:
        for a in range(3):
            i, j = sorted((int(tri[a]), int(tri[(a + 1) % 3])))
            edges.add((i, j))
    return Graph(v, np.array(sorted(edges), dtype=int))


def path_length(adj: sp.csr_array, path: list[int]) -> float:
    return float(sum(adj[path[k], path[k + 1]] for k in range(len(path) - 1)))


def components(graph: Graph) -> np.ndarray:
    """Connected-component label (n,) of every vertex."""
    return connected_components(adjacency(graph), directed=False)[1]
