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
