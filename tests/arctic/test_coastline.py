"""Convex decomposition invariants, conservative simplification, real Natural Earth land."""
from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import given, settings, strategies as st

from pipeline.arctic import coastline as ob
from pipeline.arctic.params import ObstacleParams
from pipeline.core.paths import resolve_data_dir
from pipeline.core.scenario import scenario_from_dict

CARTOPY = resolve_data_dir() / "cartopy"
needs_ne = pytest.mark.skipif(not (CARTOPY / "shapefiles").is_dir(), reason="Natural Earth data not available")


def _check_all(pieces, land):
    rep = ob.check_decomposition(pieces, land, land)
    assert rep["all_convex"] and rep["union_rel_area_difference"] <= 1e-9
    assert rep["overlap_rel_area"] <= 1e-9                      # pieces tile, no overlaps
    return rep


def test_l_shape_and_comb():
    L = shapely.Polygon([(0, 0), (4, 0), (4, 1), (1, 1), (1, 4), (0, 4)])
    pieces = ob.convex_decomposition(L)
    assert len(pieces) == 2
    _check_all(pieces, L)
    comb = shapely.Polygon([(0, 0), (7, 0), (7, 3), (6, 3), (6, 1), (5, 1), (5, 3), (4, 3), (4, 1), (3, 1),
                            (3, 3), (2, 3), (2, 1), (1, 1), (1, 3), (0, 3)])
    pieces = ob.convex_decomposition(comb)
    _check_all(pieces, comb)
    assert len(pieces) <= 4 * 4                                  # Hertel-Mehlhorn: <= 4 x optimum (4 teeth)


def test_polygon_with_hole():
    ring = shapely.box(0, 0, 10, 10).difference(shapely.box(3, 3, 7, 7))
    pieces = ob.convex_decomposition(ring)
    _check_all(pieces, ring)
    assert not any(shapely.Polygon(p).contains(shapely.Point(5, 5)) for p in pieces)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000))
def test_random_star_polygons(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(5, 30))
    ang = np.sort(rng.uniform(0, 2 * np.pi, n))
    r = rng.uniform(0.3, 1.0, n)
    poly = shapely.make_valid(shapely.Polygon(np.column_stack([r * np.cos(ang), r * np.sin(ang)])))
    poly = max(shapely.get_parts(poly), key=lambda p: p.area) if poly.geom_type != "Polygon" else poly
    pieces = ob.convex_decomposition(poly)
    _check_all(pieces, poly)
    assert len(pieces) <= max(1, len(poly.exterior.coords) - 3)   # never more than the triangles


def test_pieces_pass_scenario_validator():
    poly = shapely.Polygon([(0, 0), (4, 0), (4, 1), (1, 1), (1, 4), (0, 4)])
    obs = [{"type": "polygon", "vertices": p.tolist()} for p in ob.convex_decomposition(poly)]
    sc = scenario_from_dict({
        "name": "t", "domain": {"xmin": -1, "xmax": 6, "ymin": -1, "ymax": 6}, "obstacles": obs,
        "kernel": {"lengthscale": 1, "variance": 1, "noise_variance": 0.01}, "test_points": [[3, 3]],
        "start": [5, 5], "goal": [-0.5, -0.5], "budget": 20, "n_measurements": 5,
    })
    assert len(sc.obstacles) == 2


def test_conservative_simplification_covers_land():
    rng = np.random.default_rng(1)
    ang = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    r = 1 + 0.05 * rng.standard_normal(400)
    land = shapely.MultiPolygon([shapely.Polygon(np.column_stack([r * np.cos(ang), r * np.sin(ang)])),
                                 shapely.box(2.0, 2.0, 2.01, 2.01)])
    s, info = ob.simplify_conservative(land, 0.05, (-3, -3, 3, 3), tuple(ObstacleParams().buffer_factors))
    assert shapely.difference(land, s).area <= 1e-12 * land.area
    assert shapely.get_num_coordinates(s) < shapely.get_num_coordinates(land)
    assert info["uncovered_area"] == 0.0


def test_small_islands_never_navigable():
    big = shapely.box(0, 0, 5, 5)
    tiny = shapely.Polygon([(7, 7), (7.1, 7), (7.05, 7.02), (7.1, 7.1), (7, 7.1)])   # concave islet
    land = shapely.MultiPolygon([big, tiny])
    hull, n = ob.treat_small_islands(land, 0.1, "hull")
    assert n == 1 and hull.contains(tiny) and len(shapely.get_parts(hull)) == 2
    kept, _ = ob.treat_small_islands(land, 0.1, "keep")
    assert kept.equals(land)
    with pytest.raises(ob.ObstacleError):
        ob.treat_small_islands(land, 0.1, "drop")


def test_decomposition_failure_is_reported():
    square = shapely.box(0, 0, 1, 1)
    with pytest.raises(ob.ObstacleError, match="union"):
        ob.check_decomposition([np.array([[0, 0], [1, 0], [1, 0.5], [0, 0.5]], float)], square, square)
    with pytest.raises(ob.ObstacleError, match="convex"):
        ob.check_decomposition([np.array([[0, 0], [1, 0], [0.2, 0.2], [0, 1]], float)], square, square)


@needs_ne
def test_natural_earth_region_decomposition():
    import pyproj

    land = ob.load_natural_earth_land(CARTOPY, "110m")
    tf = pyproj.Transformer.from_crs("EPSG:4326", "EPSG:3413", always_xy=True)
    proj = lambda lon, lat: tuple(np.asarray(v) / 1e5 for v in tf.transform(lon, lat))
    rect = (-16.0, -16.0, -8.0, -8.0)
    true = ob.project_land(land, proj, rect, (-130, 60, -50, 89))
    assert true.area > 5
    s, _ = ob.simplify_conservative(true, 0.1, rect, tuple(ObstacleParams().buffer_factors))
    pieces = ob.convex_decomposition(s)
    rep = ob.check_decomposition(pieces, s, true)
    assert rep["true_land_uncovered_area"] <= 1e-9 * true.area
    inv = pyproj.Transformer.from_crs("EPSG:3413", "EPSG:4326", always_xy=True)
    unproj = lambda x, y: inv.transform(np.asarray(x) * 1e5, np.asarray(y) * 1e5)
    gj = ob.pieces_to_geojson(pieces, unproj)
    assert len(gj["features"]) == len(pieces)
    lon, lat = np.array(gj["features"][0]["geometry"]["coordinates"][0]).T
    assert -180 <= lon.min() and lat.min() > 55


def test_missing_shapefile(tmp_path):
    with pytest.raises(ob.ObstacleError, match="not found"):
        ob.load_natural_earth_land(tmp_path, "50m")
    with pytest.raises(ob.ObstacleError, match="resolution"):
        ob.load_natural_earth_land(tmp_path, "20m")
