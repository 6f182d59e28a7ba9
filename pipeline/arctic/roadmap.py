"""Collision-free roadmap graph over the water (pure; planning units throughout).

Construction:

1. *Candidates*: a seeded, jittered square lattice in the vertex region
   (reachable water eroded by a clearance from land, optionally intersected
   with a region of interest), plus the start and goal.
2. *Candidate graph*: candidates joined to neighbours within ~1.5 lattice
   spacings by collision-free segments; its shortest paths approximate
   geodesic (in-water) distances.
3. *Corridor*: only candidates with ``d(start, p) + d(p, goal) <=
   corridor_factor * d(start, goal)`` are kept - with a budget of
   ``budget_factor`` x the shortest path, no other point can be visited.
4. *Vertices*: the start, the goal and the corners of the string-pulled
   shortest water path between them (so the graph holds a near-shortest
   route), then (param ``scheme``) ``geodesic`` = farthest-point sampling in
   geodesic distance up to ``n_vertices``, or ``lattice`` = a hexagonal
   lattice of spacing ``spacing``.
5. *Edges*: straight segments that clear every obstacle
   (:func:`pipeline.core.geometry.segments_collide`, the check the scenario
   validator uses) between vertices whose geodesic Voronoi cells touch, plus
   the visibility-restricted Gabriel graph up to ``max_edge_length``.
   Voronoi neighbours without a clear segment are joined along their water
   path, string-pulled into few visible segments (adding vertices), when the
   graph would otherwise be disconnected or detour by more than
   ``detour_factor`` (the latter only while fewer than ``max_vertices``).
6. Vertices on no simple start-goal path (dead ends, loops hanging off a
   single vertex) are pruned (``prune``): a budgeted simple-path planner can
   never use them.

Start is vertex 0 and goal vertex 1.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import shapely
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree

from ..core.errors import PipelineError
from ..core.graph import Graph, GraphError, adjacency, components, path_length, shortest_path_lengths
from ..core.graph import shortest_path as _graph_shortest_path
from ..core.geometry import Polygon, segments_collide
from .frame import PlanningFrame
from .params import ArcticError, RoadmapParams

__all__ = [
    "RoadmapError",
    "Roadmap",
    "candidate_lattice",
    "hex_lattice",
    "candidate_graph",
    "geodesic_fps",
    "voronoi_adjacency",
    "string_pull",
    "shortest_path",
    "build_roadmap",
    "build_arctic_roadmap",
]


class RoadmapError(PipelineError, ValueError):
    """Bad roadmap input (start/goal outside the water) or an unconnectable graph."""


@dataclass(frozen=True)
class Roadmap(Graph):
    """A :class:`~pipeline.core.graph.Graph` over the water (start vertex 0, goal 1)
    with its construction record ``info``."""

    info: dict = field(default_factory=dict)


def candidate_lattice(region, spacing: float, rng: np.random.Generator, jitter: float = 0.3) -> np.ndarray:
    """Jittered square-lattice points (n, 2) inside ``region`` (shapely geometry).

    ``spacing`` in planning units; each point moves by up to ``jitter * spacing``
    (seeded through ``rng``) before the containment test.
    """
    x0, y0, x1, y1 = region.bounds
    xs = np.arange(x0 + spacing / 2, x1, spacing)
    ys = np.arange(y0 + spacing / 2, y1, spacing)
    gx, gy = np.meshgrid(xs, ys)
    p = np.column_stack([gx.ravel(), gy.ravel()])
    p = p + rng.uniform(-jitter, jitter, p.shape) * spacing
    return p[shapely.contains_xy(region, p[:, 0], p[:, 1])]


def hex_lattice(region, spacing: float) -> np.ndarray:
    """Hexagonal lattice points (n, 2) with nearest-neighbour distance ``spacing`` inside ``region``."""
    x0, y0, x1, y1 = region.bounds
    dy = spacing * np.sqrt(3) / 2
    pts = []
    for r, y in enumerate(np.arange(y0 + dy / 2, y1, dy)):
        xs = np.arange(x0 + (spacing / 2 if r % 2 else 0.0) + spacing / 4, x1, spacing)
        pts.append(np.column_stack([xs, np.full_like(xs, y)]))
    p = np.concatenate(pts) if pts else np.zeros((0, 2))
    return p[shapely.contains_xy(region, p[:, 0], p[:, 1])]


def candidate_graph(points: np.ndarray, obstacles, radius: float) -> csr_matrix:
    """Symmetric sparse graph (n, n) joining points closer than ``radius`` by collision-free segments.

    Weights are Euclidean lengths (planning units).
    """
    pairs = cKDTree(points).query_pairs(radius, output_type="ndarray")
    if len(pairs) == 0:
        return csr_matrix((len(points), len(points)))
    ok = ~segments_collide(obstacles, points[pairs[:, 0]], points[pairs[:, 1]])
    pairs = pairs[ok]
    w = np.linalg.norm(points[pairs[:, 0]] - points[pairs[:, 1]], axis=1)
    w = np.maximum(w, 1e-12)
    n = len(points)
    return coo_matrix((np.r_[w, w], (np.r_[pairs[:, 0], pairs[:, 1]], np.r_[pairs[:, 1], pairs[:, 0]])),
                      shape=(n, n)).tocsr()


def geodesic_fps(graph: csr_matrix, seeds: list[int], n_total: int) -> list[int]:
    """Farthest-point sampling in graph distance: ``seeds`` then nodes until ``n_total``.

    Returns node indices; unreachable nodes are never chosen.
    """
    chosen = list(seeds)
    d = np.min(np.atleast_2d(dijkstra(graph, indices=chosen)), axis=0)
    while len(chosen) < n_total:
        finite = np.isfinite(d)
        if not finite.any() or d[finite].max() <= 0:
            break
        i = int(np.flatnonzero(finite)[np.argmax(d[finite])])
        chosen.append(i)
        d = np.minimum(d, dijkstra(graph, indices=i))
    return chosen


def voronoi_adjacency(graph: csr_matrix, sites: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """Pairs of ``sites`` positions (p, 2) whose geodesic Voronoi cells touch, and each node's site.

    Returns ``(pairs, label)``: ``pairs[k] = (a, b)`` indexes into ``sites``
    (a < b); ``label`` (n,) is the position of each node's nearest site, -1
    where unreachable.
    """
    _, _, src = dijkstra(graph, indices=sites, min_only=True, return_predecessors=True)
    pos = {s: k for k, s in enumerate(sites)}
    label = np.array([pos.get(int(s), -1) for s in src])
    g = graph.tocoo()
    la, lb = label[g.row], label[g.col]
    keep = (la >= 0) & (lb >= 0) & (la < lb)
    pairs = np.unique(np.column_stack([la[keep], lb[keep]]), axis=0) if keep.any() else np.zeros((0, 2), int)
    return pairs.astype(int), label


def string_pull(path_points: np.ndarray, obstacles) -> list[int]:
    """Indices into ``path_points`` (k, 2) of a visible shortcut chain from first to last.

    Greedy: from the current point jump to the farthest later point whose
    straight segment is collision-free. Always includes 0 and k - 1.
    """
    k = len(path_points)
    out = [0]
    i = 0
    while i < k - 1:
        later = np.arange(i + 1, k)
        hit = segments_collide(obstacles, np.repeat(path_points[i:i + 1], len(later), axis=0), path_points[later])
        vis = later[~hit]
        j = int(vis.max()) if len(vis) else i + 1
        out.append(j)
        i = j
    return out


def visibility_gabriel_edges(vertices: np.ndarray, obstacles, max_length: float) -> np.ndarray:
    """Gabriel graph restricted to visibility: edges (e, 2), i < j.

    ``(i, j)`` is kept when the segment is collision-free, no longer than
    ``max_length`` and no vertex ``k`` with visible ``(i, k)`` and ``(k, j)``
    lies strictly inside the circle with diameter ``ij``
    (``d_ik^2 + d_kj^2 < d_ij^2``).
    """
    v = np.asarray(vertices, float)
    n = len(v)
    d = np.linalg.norm(v[:, None] - v[None], axis=2)
    iu, ju = np.triu_indices(n, 1)
    short = d[iu, ju] <= max_length
    iu, ju = iu[short], ju[short]
    vis = np.zeros((n, n), bool)
    if len(iu):
        ok = ~segments_collide(obstacles, v[iu], v[ju])
        vis[iu[ok], ju[ok]] = True
        vis |= vis.T
    out = []
    d2 = d * d
    for i, j in zip(*np.nonzero(np.triu(vis, 1))):
        inside = (d2[i] + d2[j] < d2[i, j] - 1e-12) & vis[i] & vis[j]
        if not inside.any():
            out.append((int(i), int(j)))
    return np.array(out, int).reshape(-1, 2)


def prune_off_path(vertices: np.ndarray, edges: np.ndarray, s: int = 0, g: int = 1) -> tuple[np.ndarray, np.ndarray, int]:
    """Keep only vertices that lie on some simple ``s``-``g`` path.

    With a virtual edge ``s``-``g`` added, a vertex is on a simple ``s``-``g``
    path exactly when it shares a biconnected block with that edge; dead ends
    and loops hanging off one articulation vertex are dropped (a budgeted
    simple-path planner can never use them). Returns ``(vertices, edges,
    n_removed)`` with indices compacted (order kept, so ``s``/``g`` stay 0/1
    when they are 0/1).
    """
    import networkx as nx

    v = np.asarray(vertices, float)
    e = np.asarray(edges, int).reshape(-1, 2)
    G = nx.Graph()
    G.add_nodes_from(range(len(v)))
    G.add_edges_from(map(tuple, e.tolist()))
    G.add_edge(s, g)
    keep = {s, g}
    for block in nx.biconnected_component_edges(G):
        block = list(block)
        if any({a, b} == {s, g} for a, b in block):
            keep.update(x for ab in block for x in ab)
    alive = np.zeros(len(v), bool)
    alive[list(keep)] = True
    new = -np.ones(len(v), int)
    new[alive] = np.arange(alive.sum())
    ea = e[alive[e[:, 0]] & alive[e[:, 1]]]
    return v[alive], new[ea], int((~alive).sum())


def _path_nodes(pred: np.ndarray, s: int, t: int) -> list[int]:
    path = [t]
    while path[-1] != s:
        p = int(pred[path[-1]])
        if p < 0:
            return []
        path.append(p)
    return path[::-1]


def _link_endpoints(cands: np.ndarray, obstacles, radius: float) -> csr_matrix:
    """Edges from nodes 0 and 1 (start, goal) to visible candidates within ``radius``.

    The start and goal may sit closer to land than the clearance, so they get
    a wider neighbourhood than the lattice nodes.
    """
    tree = cKDTree(cands)
    rows, cols, ws = [], [], []
    for e in (0, 1):
        nb = np.array([j for j in tree.query_ball_point(cands[e], radius) if j != e], dtype=int)
        if len(nb) == 0:
            continue
        ok = ~segments_collide(obstacles, np.repeat(cands[e:e + 1], len(nb), 0), cands[nb])
        w = np.maximum(np.linalg.norm(cands[nb[ok]] - cands[e], axis=1), 1e-12)
        rows += [e] * int(ok.sum()) + list(nb[ok])
        cols += list(nb[ok]) + [e] * int(ok.sum())
        ws += list(w) + list(w)
    return coo_matrix((ws, (rows, cols)), shape=(len(cands), len(cands))).tocsr()


def _graph_distance(vertices: np.ndarray, edges: set, i: int, j: int) -> float:
    """Shortest-path length between vertices ``i`` and ``j`` over ``edges`` (inf if disconnected)."""
    e = np.array(sorted(edges), int).reshape(-1, 2)
    return float(shortest_path_lengths(Graph(np.asarray(vertices, float), e), int(i))[j])


def _components(n: int, edges: np.ndarray) -> np.ndarray:
    """Connected-component label (n,) of each of ``n`` vertices joined by ``edges``."""
    return components(Graph(np.zeros((n, 2)), np.asarray(edges, int).reshape(-1, 2)))


def shortest_path(vertices: np.ndarray, edges: np.ndarray, s: int, g: int) -> tuple[float, list[int]]:
    """Length (planning units) and vertex list of the shortest ``s``-``g`` path
    (:func:`pipeline.core.graph.shortest_path`)."""
    graph = Graph(np.asarray(vertices, float), np.asarray(edges, int).reshape(-1, 2))
    try:
        path = _graph_shortest_path(graph, int(s), int(g))
    except GraphError:
        raise RoadmapError(f"goal vertex {g} is not reachable from start vertex {s}") from None
    return path_length(adjacency(graph), path), path


def build_roadmap(
    water,
    obstacles,
    start: np.ndarray,
    goal: np.ndarray,
    *,
    scheme: str,
    n_vertices: int,
    spacing: float,
    clearance: float,
    candidate_spacing: float,
    corridor_factor: float,
    max_edge_length: float,
    detour_factor: float,
    max_vertices: int,
    prune: bool,
    seed: int,
    region=None,
) -> Roadmap:
    """Build the roadmap over ``water`` (shapely, planning units) around ``obstacles``.

    The keywords are those of :class:`~pipeline.arctic.params.RoadmapParams` (which
    holds their defaults; :func:`build_arctic_roadmap` passes them).

    ``start`` / ``goal`` (2,) must lie in ``water``; ``obstacles`` are
    :mod:`pipeline.core.geometry` obstacles. ``n_vertices`` (scheme ``geodesic``,
    start and goal included; bridging vertices may add a few) or ``spacing``
    (scheme ``lattice``) set the size. See the module docstring. Returns a
    connected :class:`Roadmap` with start = 0 and goal = 1.
    """
    start = np.asarray(start, float).reshape(2)
    goal = np.asarray(goal, float).reshape(2)
    for name, p in (("start", start), ("goal", goal)):
        if not shapely.contains_xy(water, p[0], p[1]):
            raise RoadmapError(f"{name} {p.tolist()} is not in the navigable water")
    if scheme not in ("geodesic", "lattice"):
        raise RoadmapError(f"roadmap scheme must be 'geodesic' or 'lattice', got {scheme!r}")
    if n_vertices < 2 or corridor_factor < 1 or candidate_spacing <= 0:
        raise RoadmapError("need n_vertices >= 2, corridor_factor >= 1 and candidate_spacing > 0")
    core = water.buffer(-clearance) if clearance > 0 else water
    if region is not None:
        core = shapely.intersection(core, region)
    rng = np.random.default_rng(seed)
    cands = np.vstack([start, goal, candidate_lattice(core, candidate_spacing, rng, jitter=0.2)])
    graph = candidate_graph(cands, obstacles, 1.5 * candidate_spacing * np.sqrt(2))
    # the start and goal may sit closer to land than the clearance: join them to more neighbours
    ends = _link_endpoints(cands, obstacles, 4 * candidate_spacing)
    graph = graph.maximum(ends)
    ds, dg = dijkstra(graph, indices=[0, 1])
    if not np.isfinite(ds[1]):
        raise RoadmapError(
            "start and goal are not connected through water with the given clearance "
            f"({clearance} units) at candidate spacing {candidate_spacing}"
        )
    keep = np.flatnonzero(ds + dg <= corridor_factor * ds[1])       # includes 0 and 1
    sub = graph[keep][:, keep]
    pts = cands[keep]
    # the taut water path start -> goal: its corners are vertices, so the graph holds a near-shortest route
    _, pred0 = dijkstra(sub, indices=0, return_predecessors=True)
    taut = _path_nodes(pred0, 0, 1)
    corners = [taut[c] for c in string_pull(pts[taut], obstacles)[1:-1]] if taut else []
    if scheme == "geodesic":
        sites = geodesic_fps(sub, [0, 1] + corners, max(n_vertices, 2 + len(corners)))
    else:
        lat = hex_lattice(shapely.MultiPoint(pts).convex_hull.buffer(spacing), spacing)
        _, near = cKDTree(pts).query(lat, distance_upper_bound=0.75 * candidate_spacing)
        near = np.unique(near[near < len(pts)])
        far = np.linalg.norm(pts[near, None] - np.array([start, goal])[None], axis=2).min(axis=1) > 0.5 * spacing
        sites = list(dict.fromkeys([0, 1] + corners + [int(i) for i in near[far]]))
    pairs, _ = voronoi_adjacency(sub, sites)
    verts = [pts[s] for s in sites]
    edges: set[tuple[int, int]] = set()
    vis = ~segments_collide(obstacles, pts[np.array(sites)[pairs[:, 0]]], pts[np.array(sites)[pairs[:, 1]]]) \
        if len(pairs) else np.zeros(0, bool)
    edges.update((int(i), int(j)) for (i, j), ok in zip(pairs, vis) if ok)
    edges.update(tuple(x) for x in visibility_gabriel_edges(np.array(verts), obstacles, max_edge_length).tolist())
    # blocked Voronoi neighbours: join along the water path when the graph detours too much
    geo, pred = dijkstra(sub, indices=sites, return_predecessors=True)
    blocked = pairs[~vis]
    n_bridge_v = n_bridge_e = 0
    order = np.argsort([geo[i, sites[j]] for i, j in blocked]) if len(blocked) else []
    for i, j in blocked[order] if len(blocked) else []:
        cur = _graph_distance(np.array(verts), edges, int(i), int(j))
        g = geo[i, sites[j]]
        essential = not np.isfinite(cur)
        if not essential and (cur <= detour_factor * g or len(verts) >= max_vertices):
            continue
        path = _path_nodes(pred[i], sites[i], sites[j])
        if not path:
            continue
        chain = string_pull(pts[path], obstacles)
        prev = int(i)
        for c in chain[1:-1]:
            verts.append(pts[path[c]])
            k = len(verts) - 1
            edges.add((min(prev, k), max(prev, k)))
            prev = k
            n_bridge_v += 1
            n_bridge_e += 1
        edges.add((min(prev, int(j)), max(prev, int(j))))
        n_bridge_e += 1
    n_pruned = 0
    if prune:
        v_arr, e_arr, n_pruned = prune_off_path(np.array(verts), np.array(sorted(edges), int))
        verts, edges = list(v_arr), {tuple(x) for x in e_arr.tolist()}
    verts = np.array(verts)
    e = np.array(sorted(edges), int).reshape(-1, 2)
    comp = _components(len(verts), e)
    if len(np.unique(comp)) > 1:
        raise RoadmapError(f"roadmap is disconnected into {len(np.unique(comp))} components")
    if segments_collide(obstacles, verts[e[:, 0]], verts[e[:, 1]]).any():
        raise RoadmapError("internal error: a roadmap edge crosses an obstacle")
    deg = np.bincount(e.ravel(), minlength=len(verts))
    length, path = shortest_path(verts, e, 0, 1)
    info = {
        "scheme": scheme,
        "n_vertices": int(len(verts)),
        "n_edges": int(len(e)),
        "n_sampled_vertices": int(len(sites)),
        "n_taut_path_corners": int(len(corners)),
        "n_bridge_vertices": int(n_bridge_v),
        "n_bridge_edges": int(n_bridge_e),
        "n_pruned_off_path": int(n_pruned),
        "degree_min": int(deg.min()),
        "degree_max": int(deg.max()),
        "degree_mean": float(deg.mean()),
        "shortest_path_length": length,
        "geodesic_start_goal": float(ds[1]),
        "shortest_path": [int(i) for i in path],
        "n_candidates": int(len(cands)),
        "n_corridor_candidates": int(len(keep)),
    }
    return Roadmap(verts, e, info)


# --------------------------------------------------------------------------- the Arctic roadmap

def land_union(pieces: list[np.ndarray]):
    return shapely.union_all([shapely.Polygon(v) for v in pieces]) if pieces else shapely.MultiPolygon()


def polygons(pieces: list[np.ndarray]):
    return [Polygon(np.asarray(v, float)) for v in pieces]


def latlon_point(frame: PlanningFrame, latlon, name: str) -> np.ndarray:
    try:
        lat, lon = (float(v) for v in latlon)
    except (TypeError, ValueError):
        raise ArcticError(f"{name} must be [lat, lon] in degrees, got {latlon!r}") from None
    if not (-90 <= lat <= 90 and -180 <= lon <= 180):
        raise ArcticError(f"{name} [lat, lon] = {latlon!r} is out of range")
    s, n, w, e = frame.bbox
    if not (s <= lat <= n and w <= lon <= e):
        raise ArcticError(f"{name} [lat, lon] = {latlon!r} lies outside the planning region (arctic.frame: lat "
                          f"{s:g}..{n:g}, lon {w:g}..{e:g}); the rule is a point inside it")
    x, y = frame.to_plan([lon], [lat])
    return np.array([float(x[0]), float(y[0])])


def reachable_water(frame: PlanningFrame, land, start: np.ndarray, goal: np.ndarray | None = None,
                    names: tuple = ("start", "goal"), latlons: tuple = (None, None)):
    """The water component (rectangle minus ``land``) holding ``start`` (and ``goal``).

    Raises :class:`ArcticError` when the start or goal lies outside the
    rectangle, on land, or in water not connected to the other.
    """
    rect = shapely.box(*frame.rect)
    water = shapely.difference(rect, land)
    comps = list(shapely.get_parts(water))
    found = []
    for name, p, ll in zip(names, (start, goal), latlons):
        if p is None:
            continue
        where = f"{name} {ll} (lat, lon)" if ll is not None else f"{name} {np.round(p, 4).tolist()}"
        if not shapely.contains_xy(rect, p[0], p[1]):
            raise ArcticError(f"{where} lies outside the planning domain")
        hit = [i for i, c in enumerate(comps) if shapely.contains_xy(c, p[0], p[1])]
        if not hit:
            raise ArcticError(f"{where} lies on land (inside the simplified Natural Earth land); choose open water")
        found.append(hit[0])
    if len(set(found)) > 1:
        raise ArcticError("start and goal lie in water bodies that are not connected")
    return comps[found[0]]


def build_arctic_roadmap(frame: PlanningFrame, pieces: list[np.ndarray], rp: RoadmapParams, seed: int,
                  true_land=None) -> tuple[Roadmap, dict]:
    """Roadmap over the water reachable from the start; returns ``(roadmap, metrics)``.

    Vertices are restricted to the lat/lon region; ``true_land`` (optional,
    planning units) gives a sharper "on land" error for start/goal.
    """
    t0 = time.perf_counter()
    start = latlon_point(frame, rp.start, "roadmap.start")
    goal = latlon_point(frame, rp.goal, "roadmap.goal")
    if true_land is not None:
        for name, p, ll in (("start", start, rp.start), ("goal", goal, rp.goal)):
            if shapely.contains_xy(true_land, p[0], p[1]):
                raise ArcticError(f"{name} {list(ll)} (lat, lon) lies on land (Natural Earth); choose open water")
    land = land_union(pieces)
    water = reachable_water(frame, land, start, goal, latlons=(list(rp.start), list(rp.goal)))
    target = rp.n_vertices
    rm = None
    try:
        # vertices off every simple start-goal path are pruned, so sample more until the target is met
        for n_sample in range(target, 4 * target + 1, max(2, target // 3)):
            cand = build_roadmap(
                water, polygons(pieces), start, goal, scheme=rp.scheme, n_vertices=n_sample,
                spacing=rp.spacing, clearance=rp.clearance,
                candidate_spacing=rp.candidate_spacing, corridor_factor=rp.corridor_factor,
                max_edge_length=rp.max_edge_length, detour_factor=rp.detour_factor,
                max_vertices=n_sample + rp.max_extra_vertices, prune=rp.prune_off_path,
                region=frame.region_polygon(), seed=seed,
            )
            if rm is None or abs(cand.info["n_vertices"] - target) < abs(rm.info["n_vertices"] - target):
                rm = cand
                rm.info["n_sample"] = n_sample
            if cand.info["n_vertices"] >= target or rp.scheme != "geodesic":
                break
    except RoadmapError as exc:
        raise ArcticError(str(exc)) from None
    metrics = {**rm.info, "edge_length_max": float(rm.lengths.max()), "edge_length_mean": float(rm.lengths.mean()),
               "start": start.tolist(), "goal": goal.tolist(), "seconds": round(time.perf_counter() - t0, 3)}
    return rm, metrics
