"""Roadmap: collision-free edges, connectivity, start/goal handling on synthetic maps."""
from __future__ import annotations

import numpy as np
import pytest
import shapely

from pipeline.arctic import roadmap as rm
from pipeline.core.geometry import Polygon, segments_collide

DOMAIN = shapely.box(0, 0, 10, 10)
WALLS = [np.array([[3, 0], [4, 0], [4, 7], [3, 7]], float), np.array([[6, 3], [7, 3], [7, 10], [6, 10]], float)]


#: build_roadmap's keywords for these small maps (each test overrides some).
KW = dict(scheme="geodesic", n_vertices=36, spacing=2.0, clearance=0.1, candidate_spacing=0.15, corridor_factor=1.6,
          max_edge_length=5.0, detour_factor=1.5, max_vertices=45, prune=True, seed=0)


def _kw(**kw) -> dict:
    return {**KW, **kw}


def _world(pieces=WALLS):
    land = shapely.union_all([shapely.Polygon(p) for p in pieces])
    return shapely.difference(DOMAIN, land), [Polygon(p) for p in pieces]


@pytest.mark.parametrize("scheme", ["geodesic", "lattice"])
def test_roadmap_collision_free_connected(scheme):
    water, obs = _world()
    r = rm.build_roadmap(water, obs, np.array([1.0, 1.0]), np.array([9.0, 9.0]), **_kw(scheme=scheme,
                         n_vertices=20, spacing=1.5, clearance=0.2, candidate_spacing=0.25))
    v, e = r.vertices, r.edges
    np.testing.assert_allclose(v[0], [1, 1]) and np.testing.assert_allclose(v[1], [9, 9])
    assert not segments_collide(obs, v[e[:, 0]], v[e[:, 1]]).any()
    assert len(np.unique(rm._components(len(v), e))) == 1
    assert np.all(shapely.contains_xy(water, v[:, 0], v[:, 1]))
    length, path = rm.shortest_path(v, e, 0, 1)
    assert path[0] == 0 and path[-1] == 1 and length >= np.linalg.norm(v[1] - v[0])
    # the maze forces a detour around both walls
    assert length > 12.0 and r.info["n_edges"] == len(e)


def test_roadmap_is_deterministic():
    water, obs = _world()
    kw = _kw(n_vertices=15, clearance=0.2, candidate_spacing=0.25, seed=3)
    a = rm.build_roadmap(water, obs, np.array([1.0, 1.0]), np.array([9.0, 9.0]), **kw)
    b = rm.build_roadmap(water, obs, np.array([1.0, 1.0]), np.array([9.0, 9.0]), **kw)
    np.testing.assert_array_equal(a.vertices, b.vertices)
    np.testing.assert_array_equal(a.edges, b.edges)


def test_start_on_land_and_disconnected():
    water, obs = _world()
    with pytest.raises(rm.RoadmapError, match="start"):
        rm.build_roadmap(water, obs, np.array([3.5, 3.0]), np.array([9.0, 9.0]), **KW)
    wall = [np.array([[4.9, 0], [5.1, 0], [5.1, 10], [4.9, 10]], float)]
    water2, obs2 = _world(wall)
    with pytest.raises(rm.RoadmapError, match="not"):
        rm.build_roadmap(water2, obs2, np.array([1.0, 1.0]), np.array([9.0, 9.0]), **_kw(candidate_spacing=0.25))


def test_prune_off_path_drops_dead_ends():
    v = np.array([[0, 0], [2, 0], [1, 1], [1, -1], [5, 5], [6, 6]], float)
    e = np.array([[0, 2], [2, 1], [0, 3], [3, 1], [1, 4], [4, 5], [5, 1]])
    # 4-5 form a loop hanging off the goal: never on a simple path
    v2, e2, n = rm.prune_off_path(v, e)
    assert n == 2 and len(v2) == 4 and e2.max() == 3


def test_string_pull_and_gabriel():
    water, obs = _world()
    pts = np.array([[1, 8], [2, 8], [3.5, 8], [5, 8], [5, 2], [8, 2]], float)
    chain = rm.string_pull(pts, obs)
    assert chain[0] == 0 and chain[-1] == len(pts) - 1
    assert not segments_collide(obs, pts[chain[:-1]], pts[chain[1:]]).any()
    e = rm.visibility_gabriel_edges(np.array([[0, 0], [1, 0], [2, 0]], float), [], 5.0)
    assert {tuple(x) for x in e.tolist()} == {(0, 1), (1, 2)}
