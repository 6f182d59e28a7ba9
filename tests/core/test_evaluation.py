import numpy as np
import pytest

from pipeline.core.evaluation import arc_length_samples, evaluate_path, polyline_length, verify_route
from pipeline.core.gp import posterior_trace
from pipeline.core.routes import PlanResult, finish_route


def test_arc_length_samples_spacing_and_endpoints():
    path = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 3.0]])
    pts = arc_length_samples(path, 9)
    assert np.array_equal(pts[0], path[0]) and np.array_equal(pts[-1], path[-1])
    gaps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    # all samples on the path; consecutive arc-length gaps equal (0.5), the corner one shorter in chord
    np.testing.assert_allclose(np.sort(gaps)[1:], 0.5, atol=1e-12)
    assert polyline_length(path) == 4.0


def test_arc_length_ignores_repeated_points():
    path = np.array([[0.0, 0.0], [0.0, 0.0], [2.0, 0.0], [2.0, 0.0]])
    np.testing.assert_allclose(arc_length_samples(path, 5)[:, 0], [0, 0.5, 1, 1.5, 2])


def test_evaluate_path_uses_equispaced_measurements(scenario):
    # start (0.5, 0.5) -> (0.5, 3.5) -> goal (3.5, 3.5): 3 up, then 3 right, length 6
    path = np.array([scenario.start, [0.5, 3.5], scenario.goal])
    n = scenario.n_measurements
    s = np.linspace(0.0, 6.0, n)                       # arc length of each measurement
    expected = np.where((s <= 3.0)[:, None], np.column_stack([np.full(n, 0.5), 0.5 + s]),
                        np.column_stack([0.5 + (s - 3.0), np.full(n, 3.5)]))
    j, meas = evaluate_path(scenario, path)
    np.testing.assert_allclose(meas, expected, atol=1e-12)
    assert j == pytest.approx(posterior_trace(scenario.kernel, expected, scenario.test_points), rel=1e-12)


def _route(scenario, path):
    return finish_route(scenario, "hand", PlanResult(np.asarray(path, float), "hand"), 0.0)


def good_path(scenario):
    return [scenario.start, [0.5, 2.0], [2.0, 3.5], scenario.goal]


def test_good_route_verifies(scenario):
    route = _route(scenario, good_path(scenario))
    assert route["feasible"], route["verification"]


def test_rejects_cut_between_polyline_points(scenario):
    # the two points lie outside the square but the segment between them crosses it
    route = _route(scenario, [scenario.start, [1.3, 1.3], [2.7, 2.7], scenario.goal])
    rep = verify_route(scenario, route)
    assert not rep["ok"] and rep["violations"] == ["obstacles"]
    assert rep["checks"]["obstacles"]["first_colliding_segment"] == 1


def test_rejects_over_budget(scenario):
    route = _route(scenario, [scenario.start, [0.5, 3.9], [0.1, 0.1], [0.5, 3.9], [3.9, 3.9], scenario.goal])
    rep = verify_route(scenario, route)
    assert "budget" in rep["violations"]


def test_rejects_wrong_endpoints(scenario):
    route = _route(scenario, [[0.6, 0.5], [0.5, 2.0], [2.0, 3.5], scenario.goal])
    assert verify_route(scenario, route)["violations"] == ["endpoints"]


def test_rejects_misreported_objective(scenario):
    route = _route(scenario, good_path(scenario))
    route["objective"] *= 1 + 1e-4
    assert verify_route(scenario, route)["violations"] == ["objective"]


def test_rejects_bad_measurements(scenario):
    route = _route(scenario, good_path(scenario))
    r1 = dict(route, measurements=route["measurements"][:-1])
    assert "measurements" in verify_route(scenario, r1)["violations"]
    meas = np.array(route["measurements"])
    meas[3] += 0.01
    r2 = dict(route, measurements=meas.tolist())
    assert "measurements" in verify_route(scenario, r2)["violations"]


def test_rejects_outside_domain_and_malformed(scenario):
    route = _route(scenario, [scenario.start, [-0.5, 2.0], [2.0, 3.5], scenario.goal])
    assert "domain" in verify_route(scenario, route)["violations"]
    assert "format" in verify_route(scenario, {"path": "x"})["violations"]


def test_touching_is_allowed(scenario):
    # run exactly along the square's left face x = 1.5
    route = _route(scenario, [scenario.start, [1.5, 1.0], [1.5, 3.0], [2.0, 3.5], scenario.goal])
    assert route["feasible"], route["verification"]


def test_geojson_export_round_trips_projection(scenario):
    import dataclasses

    from pyproj import Transformer

    from pipeline.core.routes import RouteError
    from pipeline.reporting.export import route_to_geojson

    route = _route(scenario, good_path(scenario))
    with pytest.raises(RouteError, match="crs"):
        route_to_geojson(route, scenario)
    geo = dataclasses.replace(scenario, crs="EPSG:3413", scale=1e5)
    fc = route_to_geojson(route, geo)
    line = np.array(fc["features"][0]["geometry"]["coordinates"])
    back = np.array(Transformer.from_crs("EPSG:4326", "EPSG:3413", always_xy=True).transform(*line.T)).T / 1e5
    np.testing.assert_allclose(back, route["path"], atol=1e-9)
    assert len(fc["features"]) == 1 + scenario.n_measurements

def test_batched_arc_samples_equal_single():
    from pipeline.core.evaluation import arc_length_samples_batch

    rng = np.random.default_rng(4)
    paths = np.cumsum(rng.uniform(-1, 1, (3, 7, 2)), axis=1)
    np.testing.assert_allclose(arc_length_samples_batch(paths, 11), [arc_length_samples(p, 11) for p in paths],
                               atol=1e-12)
