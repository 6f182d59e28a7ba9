"""Property-based checks (hypothesis, modest example counts): the verifier against a brute-force
dense check, convex decomposition invariants on polygons with holes, and ellipse containment of
refined segments."""
import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st

from pipeline.core.evaluation import polyline_length, verify_route
from pipeline.core.routes import PlanResult, finish_route
from pipeline.core.scenario import ScenarioError, scenario_from_dict

SETTINGS = dict(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                        HealthCheck.filter_too_much])

coord = st.floats(0.5, 9.5, allow_nan=False)


@st.composite
def obstacle(draw):
    cx, cy = draw(coord), draw(coord)
    if draw(st.booleans()):
        return {"type": "circle", "center": [cx, cy], "radius": draw(st.floats(0.2, 1.5))}
    k = draw(st.integers(3, 8))
    ang = np.sort(np.array(draw(st.lists(st.floats(0, 2 * np.pi), min_size=k, max_size=k, unique=True))))
    r = draw(st.floats(0.3, 1.5))
    pts = np.stack([cx + r * np.cos(ang), cy + r * np.sin(ang)], 1)
    hull = shapely.convex_hull(shapely.MultiPoint(pts))
    assume(hull.geom_type == "Polygon" and hull.area > 1e-2)
    v = np.asarray(shapely.orient_polygons(hull).exterior.coords)[:-1]
    return {"type": "polygon", "vertices": v.tolist()}


def _depth_dense(obstacles, path, n=400):
    """Brute force: the smallest signed distance over dense samples of every piece."""
    t = np.linspace(0, 1, n)[None, :, None]
    pts = (path[:-1, None] + t * (path[1:] - path[:-1])[:, None]).reshape(-1, 2)
    return min(float(o.signed_distance(pts).min()) for o in obstacles)


@settings(**SETTINGS)
@given(st.lists(obstacle(), min_size=1, max_size=4),
       st.lists(st.tuples(coord, coord), min_size=2, max_size=6))
def test_verifier_agrees_with_dense_check(obs, pts):
    path = np.array(pts, float)
    d = {"name": "prop", "domain": {"xmin": 0, "xmax": 10, "ymin": 0, "ymax": 10}, "obstacles": obs,
         "kernel": {"lengthscale": 1.0, "variance": 1.0, "noise_variance": 0.1}, "test_points": [[5, 5]],
         "start": path[0].tolist(), "goal": path[-1].tolist(), "budget": 1e3, "n_measurements": 5}
    try:
        sc = scenario_from_dict(d)
    except ScenarioError:
        assume(False)
    route = finish_route(sc, "prop", PlanResult(path, "prop"), 0.0)
    rep = verify_route(sc, route)
    depth = _depth_dense(sc.obstacles, path)
    # a piece's dense samples 400 apart resolve depth to about length/400; decide only outside that band
    band = max(polyline_length(path) / 400.0, 1e-3)
    event("colliding" if depth < -band else "clear" if depth > band else "grazing")
    if depth < -band:
        assert not rep["ok"] and "obstacles" in rep["violations"]
    elif depth > band:
        assert rep["checks"]["obstacles"]["ok"]
    assert rep["ok"] == (not rep["violations"])
    assert route["feasible"] == rep["ok"]
    # every other claim re-derives: only the obstacle check can fail here
    assert set(rep["violations"]) <= {"obstacles"}


@st.composite
def polygon_with_holes(draw):
    k = draw(st.integers(5, 14))
    ang = np.sort(np.array(draw(st.lists(st.floats(0, 2 * np.pi), min_size=k, max_size=k, unique=True))))
    assume(np.min(np.diff(np.concatenate([ang, [ang[0] + 2 * np.pi]]))) > 0.05)
    rad = np.array(draw(st.lists(st.floats(2.0, 5.0), min_size=k, max_size=k)))
    shell = np.stack([rad * np.cos(ang), rad * np.sin(ang)], 1)
    holes = []
    if draw(st.booleans()):
        hr = draw(st.floats(0.2, 0.9))
        m = draw(st.integers(3, 6))
        ha = np.linspace(0, 2 * np.pi, m, endpoint=False) + draw(st.floats(0, 1))
        holes.append(np.stack([hr * np.cos(ha), hr * np.sin(ha)], 1)[::-1])
    poly = shapely.Polygon(shell, holes)
    assume(poly.is_valid and poly.area > 1.0)
    return poly


@settings(**SETTINGS)
@given(polygon_with_holes())
def test_convex_decomposition_invariants(poly):
    from pipeline.arctic.coastline import _is_convex_ccw, convex_decomposition

    pieces = convex_decomposition(poly)
    assert pieces
    assert all(_is_convex_ccw(v) for v in pieces)                   # convex, counter-clockwise
    polys = [shapely.Polygon(v) for v in pieces]
    union = shapely.union_all(polys)
    tol = 1e-9 * poly.area
    assert shapely.symmetric_difference(union, poly).area <= tol    # union equals the input
    assert abs(sum(p.area for p in polys) - poly.area) <= tol       # no overlap beyond tolerance
    for h in poly.interiors:                                        # holes stay free
        assert shapely.intersection(union, shapely.Polygon(h)).area <= tol


@pytest.fixture(scope="module")
def seg_scenario():
    return scenario_from_dict({
        "name": "seg", "domain": {"xmin": -3, "xmax": 3, "ymin": -3, "ymax": 3},
        "obstacles": [{"type": "circle", "center": [0.0, 1.2], "radius": 0.3}],
        "kernel": {"lengthscale": 0.5, "variance": 1.0, "noise_variance": 0.1},
        "test_points": [[-1.0, 1.0], [1.0, -1.0], [0.0, 2.0]],
        "start": [-2.0, 0.0], "goal": [2.0, 0.0], "budget": 10.0, "n_measurements": 10,
    })


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.floats(-2.5, -0.5), st.floats(-1.0, 0.8), st.floats(0.5, 2.5), st.floats(-1.0, 0.8),
       st.floats(1.0, 1.8))
def test_refined_segment_stays_in_its_ellipse(seg_scenario, ux, uy, vx, vy, stretch):
    from pipeline.planning.refinement import refine_segment
    from pipeline.planning.params import PlannerParams

    u, v = np.array([ux, uy]), np.array([vx, vy])
    L = float(np.linalg.norm(v - u)) * stretch
    seg = refine_segment(0, u, v, L, seg_scenario, 6, PlannerParams().refinement)
    poly = seg.polyline
    assert polyline_length(poly) <= L
    f = np.linalg.norm(poly - u, axis=1) + np.linalg.norm(poly - v, axis=1)
    assert np.all(f <= L * (1 + 1e-12))
