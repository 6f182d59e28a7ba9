"""The verifier's optional check against true land (a GeoJSON the scenario names)."""
import dataclasses
import json

import numpy as np

from pipeline.core.evaluation import verify_route
from pipeline.core.routes import PlanResult, finish_route


def _route(scenario, path):
    return finish_route(scenario, "test", PlanResult(path=np.asarray(path, float), status="ok"), 0.0)


def _land(tmp_path, ring):
    p = tmp_path / "land.geojson"
    p.write_text(json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {}, "geometry": {"type": "Polygon", "coordinates": [ring]}}]}))
    return p


def test_route_over_true_land_is_infeasible(scenario, tmp_path):
    # an island the convex obstacles do not know about, on the first leg of the route
    land = _land(tmp_path, [[1.0, 0.4], [1.2, 0.4], [1.2, 0.6], [1.0, 0.6], [1.0, 0.4]])
    path = [[0.5, 0.5], [2.6, 0.3], [3.8, 0.3], [3.8, 3.5], [3.5, 3.5]]
    sc = dataclasses.replace(scenario, meta={"land_geojson": str(land)})
    plain = verify_route(scenario, _route(scenario, path))
    assert plain["ok"] and "land" not in plain["checks"]
    rep = verify_route(sc, _route(sc, path))
    assert not rep["ok"] and "land" in rep["violations"]
    assert rep["checks"]["land"]["n_crossing_segments"] == 1
    assert rep["checks"]["land"]["length_over_land"] > 0.19


def test_route_clear_of_land_and_missing_file(scenario, tmp_path):
    land = _land(tmp_path, [[0.0, 3.0], [0.3, 3.0], [0.3, 3.3], [0.0, 3.3], [0.0, 3.0]])
    path = [[0.5, 0.5], [2.6, 0.3], [3.8, 0.3], [3.8, 3.5], [3.5, 3.5]]
    sc = dataclasses.replace(scenario, meta={"land_geojson": str(land)})
    rep = verify_route(sc, _route(sc, path))
    assert rep["checks"]["land"]["ok"]
    missing = dataclasses.replace(scenario, meta={"land_geojson": str(tmp_path / "nope.geojson")})
    rep = verify_route(missing, _route(missing, path))
    assert "land" in rep["violations"]


def _write(tmp_path, name, obj):
    p = tmp_path / name
    p.write_text(json.dumps(obj))
    return p


def _scenario_file(tmp_path, scenario_dict, land, units=None):
    import yaml

    d = dict(scenario_dict, meta={"land_geojson": str(land), **({"land_geojson_units": units} if units else {})})
    p = tmp_path / "sc.yaml"
    p.write_text(yaml.safe_dump(d))
    return p


def test_land_far_from_the_domain_in_its_units_is_a_scenario_error(tmp_path, scenario_dict):
    import pytest

    from pipeline.core.scenario import ScenarioError, load_scenario

    # lon/lat degrees read as planning units: nowhere near the 4 x 4 domain
    ring = [[-130.0, 70.0], [-120.0, 70.0], [-120.0, 75.0], [-130.0, 75.0], [-130.0, 70.0]]
    land = _land(tmp_path, ring)
    with pytest.raises(ScenarioError, match=r"sc\.yaml.*land\.geojson.*land_geojson_units='planning'.*rule"):
        load_scenario(_scenario_file(tmp_path, scenario_dict, land))
    # land within a domain diagonal of it is read
    near = _land(tmp_path, [[5.0, 5.0], [6.0, 5.0], [6.0, 6.0], [5.0, 5.0]])
    assert load_scenario(_scenario_file(tmp_path, scenario_dict, near)).meta["land_geojson"] == str(near)


def test_malformed_land_or_coastline_lines_are_scenario_errors(tmp_path, scenario_dict):
    import pytest

    from pipeline.core.scenario import ScenarioError, load_scenario

    line = {"type": "Feature", "properties": {},
            "geometry": {"type": "LineString", "coordinates": [[1.0, 1.0], [2.0, 2.0]]}}
    cases = {
        "lines.geojson": ({"type": "FeatureCollection", "features": [line]}, "no land polygon \\(LineString\\)"),
        "empty.geojson": ({"type": "FeatureCollection", "features": []}, "no land polygon"),
        "list.geojson": ([], "is a JSON list"),
        "null.geojson": ({"type": "FeatureCollection", "features": [{"type": "Feature", "geometry": None}]},
                         "feature 0 has no geometry"),
        "dict.geojson": ({"type": "FeatureCollection", "features": {"a": 1}}, "must be a list"),
        "junk.geojson": ({"type": "Polygon", "coordinates": "x"}, "feature 0: not a GeoJSON geometry"),
    }
    for name, (obj, rule) in cases.items():
        f = _write(tmp_path, name, obj)
        with pytest.raises(ScenarioError, match=rule):
            load_scenario(_scenario_file(tmp_path, scenario_dict, f))
