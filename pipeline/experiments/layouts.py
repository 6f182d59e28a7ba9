"""Random map layouts of the paper's recipe, for the random-layout benchmark.

A layout is a :class:`~pipeline.core.scenario.Scenario` on a square domain
(default 3.5 x 3.5) with random convex obstacles (polygons: convex hulls of
random points around a centre; circles), a roadmap of about ``n_vertices``
vertices and ``n_edges`` straight collision-free edges built automatically
over the free space, and the paper's kernel, budget and measurement count.
Instances of a layout (start/goal vertices >= ``min_separation`` apart,
uniform free-space test points) come from
:func:`pipeline.experiments.synthetic.synthetic_instance`.

Kinds: ``cluttered`` (the paper's 12 obstacles), ``sparse`` (4) and ``open``
(none). Everything is deterministic in the seed.
"""
from __future__ import annotations

import numpy as np

from ..core.geometry import Circle, Domain, Polygon, segments_collide
from ..core.graph import Graph, components, delaunay_graph
from ..core.gp import SEKernel
from ..core.scenario import Scenario

__all__ = ["LAYOUT_KINDS", "random_layout", "random_obstacles", "random_shape", "recipe_circle", "roadmap_over_free_space"]

#: Obstacle count per layout kind.
LAYOUT_KINDS = {"cluttered": 12, "sparse": 4, "open": 0}


def _clearance(obstacles, p: np.ndarray) -> np.ndarray:
    """Distance-like clearance (n,) of points ``p`` (n, 2) from all obstacles (inf if none)."""
    d = np.full(len(p), np.inf)
    for o in obstacles:
        d = np.minimum(d, o.signed_distance(p))
    return d


def recipe_circle(centre: np.ndarray, radius: float) -> Circle:
    """The recipes' circle obstacle of bounding radius ``radius`` around ``centre`` (2,): radius ``0.75 radius``."""
    return Circle(center=centre, radius=float(0.75 * radius))


def random_shape(rng: np.random.Generator, centre: np.ndarray, radius: float,
                 circle_fraction: float = 0.33) -> Circle | Polygon | None:
    """One convex obstacle of bounding radius ``radius`` around ``centre`` (2,): a circle of
    radius ``0.75 radius`` with probability ``circle_fraction``, else the convex hull
    (counter-clockwise) of 6 to 9 points at radii in ``[0.6, 1] radius``; None for a
    degenerate hull. Draws from ``rng`` in a fixed order (the recipes' seeds depend on it).
    """
    from scipy.spatial import ConvexHull

    if rng.random() < circle_fraction:
        return recipe_circle(centre, radius)
    k = int(rng.integers(3, 7))
    ang = np.sort(rng.uniform(0, 2 * np.pi, k + 3))
    rad = radius * rng.uniform(0.6, 1.0, k + 3)
    pts = centre + np.stack([rad * np.cos(ang), rad * np.sin(ang)], axis=1)
    v = pts[ConvexHull(pts).vertices]            # scipy gives 2-D hulls counter-clockwise
    return Polygon(vertices=v) if len(v) >= 3 else None


def random_obstacles(rng: np.random.Generator, n: int, domain: Domain, *, r_min: float = 0.15,
                     r_max: float = 0.32, gap: float = 0.15, circle_fraction: float = 0.33,
                     margin: float = 0.25, max_tries: int = 5000) -> list:
    """``n`` disjoint convex obstacles (polygons CCW and circles) at least ``gap`` apart.

    Each has a bounding radius in ``[r_min, r_max]`` and lies at least ``margin``
    inside the domain. Rejection sampling; fewer than ``n`` only if ``max_tries``
    run out (never on the default 3.5 m domain).
    """
    obs, discs = [], []          # discs: bounding (centre, radius) for the spacing test
    for _ in range(max_tries):
        if len(obs) >= n:
            break
        r = rng.uniform(r_min, r_max)
        c = rng.uniform([domain.xmin + margin + r, domain.ymin + margin + r],
                        [domain.xmax - margin - r, domain.ymax - margin - r])
        if any(np.hypot(*(c - c2)) < r + r2 + gap for c2, r2 in discs):
            continue
        shape = random_shape(rng, c, r, circle_fraction)
        if shape is None:
            continue
        obs.append(shape)
        discs.append((c, r))
    return obs


def roadmap_over_free_space(rng: np.random.Generator, domain: Domain, obstacles, *, n_vertices: int = 11,
                            n_edges: int = 22, clearance: float = 0.12, n_candidates: int = 400) -> Graph:
    """A connected roadmap of ``n_vertices`` free-space vertices and ~``n_edges`` straight
    collision-free edges.

    Vertices: farthest-point sampling over random candidates with clearance >=
    ``clearance`` from every obstacle and the domain boundary (spread over the free
    space). Edges: the collision-free Delaunay edges; a minimum spanning tree of the
    collision-free complete graph is always kept (so the roadmap is connected), then
    the shortest remaining collision-free pairs up to ``n_edges``.
    """
    lo = np.array([domain.xmin + clearance, domain.ymin + clearance])
    hi = np.array([domain.xmax - clearance, domain.ymax - clearance])
    cand = rng.uniform(lo, hi, size=(n_candidates, 2))
    cand = cand[_clearance(obstacles, cand) >= clearance]
    idx = [int(rng.integers(len(cand)))]
    d = np.linalg.norm(cand - cand[idx[0]], axis=1)
    while len(idx) < min(n_vertices, len(cand)):
        j = int(np.argmax(d))
        idx.append(j)
        d = np.minimum(d, np.linalg.norm(cand - cand[j], axis=1))
    v = cand[idx]
    n = len(v)
    ii, jj = np.triu_indices(n, 1)
    free = ~segments_collide(obstacles, v[ii], v[jj]) if obstacles else np.ones(len(ii), bool)
    length = np.linalg.norm(v[ii] - v[jj], axis=1)
    pairs = {(int(a), int(b)): float(w) for a, b, w, f in zip(ii, jj, length, free) if f}
    # minimum spanning tree (Kruskal) over the collision-free pairs
    parent = list(range(n))

    def root(a):
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    chosen = set()
    for (a, b), _ in sorted(pairs.items(), key=lambda t: t[1]):
        ra, rb = root(a), root(b)
        if ra != rb:
            parent[ra] = rb
            chosen.add((a, b))
    dela = {tuple(e) for e in delaunay_graph(v).edges.tolist()} if n >= 3 else set()
    for e in sorted((e for e in dela if e in pairs), key=pairs.get):
        if len(chosen) >= n_edges:
            break
        chosen.add(e)
    for e, _ in sorted(pairs.items(), key=lambda t: t[1]):
        if len(chosen) >= n_edges:
            break
        chosen.add(e)
    edges = np.array(sorted(chosen), dtype=int).reshape(-1, 2)
    return Graph(v, edges)


def random_layout(seed: int, kind: str = "cluttered", *, n_measurements: int, size: float = 3.5,
                  n_vertices: int = 11, n_edges: int = 22, lengthscale: float = 0.35, variance: float = 10.0,
                  noise_variance: float = 0.1, budget: float = 14.0, n_obstacles: int | None = None) -> Scenario:
    """Layout ``seed`` of ``kind`` (see :data:`LAYOUT_KINDS`) as a scenario base.

    ``n_measurements`` comes from the calling stage's params section; the other
    keywords are the layout recipe (the paper's map: 3.5 m square, 11 vertices, ...).

    Start, goal and test points are placeholders (the first two roadmap
    vertices, the vertices themselves); :func:`~pipeline.experiments.synthetic.synthetic_instance`
    replaces them.
    Retries with derived seeds until the roadmap is connected.
    """
    if kind not in LAYOUT_KINDS:
        raise ValueError(f"unknown layout kind {kind!r}; choose one of {sorted(LAYOUT_KINDS)}")
    domain = Domain(0.0, float(size), 0.0, float(size))
    n_obs = LAYOUT_KINDS[kind] if n_obstacles is None else int(n_obstacles)
    for attempt in range(100):
        rng = np.random.default_rng([int(seed), attempt])
        obstacles = random_obstacles(rng, n_obs, domain)
        graph = roadmap_over_free_space(rng, domain, obstacles, n_vertices=n_vertices, n_edges=n_edges)
        if len(graph.vertices) >= 2 and len(set(components(graph).tolist())) == 1:
            break
    else:  # pragma: no cover - never seen
        raise RuntimeError(f"no connected roadmap for layout seed {seed}")
    v = graph.vertices
    return Scenario(
        name=f"random_{kind}_{int(seed):04d}", domain=domain, obstacles=tuple(obstacles),
        kernel=SEKernel(lengthscale, variance, noise_variance), test_points=v.copy(),
        start=v[0].copy(), goal=v[1].copy(), budget=float(budget), n_measurements=int(n_measurements),
        graph=graph, meta={"layout_seed": int(seed), "layout_kind": kind},
    )
