"""Cruise-plan files: GeoJSON, GPX 1.1 (gpxpy; GDAL through pyogrio when installed) and CSV."""
import csv
import io
import json
from datetime import datetime, timedelta, timezone

import numpy as np
import pytest

from pipeline.core.routes import RouteError
from pipeline.core.scenario import load_scenario
from pipeline.planning.registry import plan
from pipeline.reporting.export import KNOT_KMH, cruise_plan, export_route
from pipeline.planning.params import PlannerParams


@pytest.fixture
def route_and_scenario(tiny_arctic):
    sc = load_scenario(tiny_arctic)
    route = plan(sc, "graph", PlannerParams())
    assert route["feasible"]
    return route, sc


def test_cruise_plan_eta_and_distance(route_and_scenario):
    route, sc = route_and_scenario
    cp = cruise_plan(route, sc, speed_knots=10.0, departure="2024-08-20T06:00:00Z")
    st = cp.stations
    assert len(st) == sc.n_measurements and st[0]["km"] == 0.0
    assert cp.length_km == pytest.approx(st[-1]["km"])
    # geodesic vs projected length: within the stereographic scale error (a few %)
    assert cp.length_km == pytest.approx(route["length"] * sc.scale / 1e3, rel=0.05)
    t0 = datetime(2024, 8, 20, 6, tzinfo=timezone.utc)
    assert abs((st[-1]["eta"] - (t0 + timedelta(hours=st[-1]["km"] / (10.0 * KNOT_KMH)))).total_seconds()) <= 0.5
    assert st[-1]["eta"].microsecond == 0
    assert np.all(np.diff([s["km"] for s in st]) > 0)
    with pytest.raises(RouteError, match="speed"):
        cruise_plan(route, sc, speed_knots=0.0, departure="2024-08-20T06:00:00Z")
    with pytest.raises(RouteError, match="ISO 8601"):
        cruise_plan(route, sc, speed_knots=5.0, departure="tomorrow")


def test_gpx_parses_with_gpxpy(route_and_scenario, tmp_path):
    gpxpy = pytest.importorskip("gpxpy")
    route, sc = route_and_scenario
    text = export_route(route, sc, "gpx", speed_knots=12.0, departure="2024-08-20T00:00:00Z")
    g = gpxpy.parse(text)
    assert g.version == "1.1" and len(g.routes) == 1 and len(g.waypoints) == sc.n_measurements
    assert len(g.routes[0].points) >= 2
    assert g.waypoints[0].time == datetime(2024, 8, 20, tzinfo=timezone.utc)
    assert all(60 < w.latitude < 90 for w in g.waypoints)
    p = tmp_path / "r.gpx"
    p.write_text(text)
    pyogrio = pytest.importorskip("pyogrio")          # GDAL's GPX driver
    layers = [name for name, _ in pyogrio.list_layers(p)]
    assert "waypoints" in layers and "routes" in layers
    wp = pyogrio.read_dataframe(p, layer="waypoints") if _has_pandas() else None
    if wp is not None:
        assert len(wp) == sc.n_measurements


def _has_pandas():
    try:
        import geopandas  # noqa: F401
        return True
    except ImportError:
        return False


def test_geojson_and_csv(route_and_scenario, tmp_path):
    route, sc = route_and_scenario
    gj = json.loads(export_route(route, sc, "geojson", speed_knots=12.0, departure="2024-08-20T00:00:00Z"))
    assert gj["features"][0]["geometry"]["type"] == "LineString"
    pts = gj["features"][1:]
    assert len(pts) == sc.n_measurements
    assert set(pts[3]["properties"]) == {"station", "lat", "lon", "km_from_start", "eta"}
    rows = list(csv.DictReader(io.StringIO(export_route(route, sc, "csv", speed_knots=12.0,
                                                        departure="2024-08-20T00:00:00Z"))))
    assert list(rows[0]) == ["index", "lat", "lon", "km_from_start", "eta_utc"]
    assert rows[-1]["eta_utc"].endswith("Z") and datetime.fromisoformat(rows[-1]["eta_utc"].replace("Z", "+00:00"))
    pyogrio = pytest.importorskip("pyogrio")
    p = tmp_path / "r.geojson"
    p.write_text(json.dumps(gj))
    info = pyogrio.read_info(p)
    assert info["features"] == sc.n_measurements + 1


def test_cli_export_formats(route_and_scenario, tiny_arctic, tmp_path):
    from pipeline.cli import main
    from pipeline.core.routes import write_route

    route, _ = route_and_scenario
    rp = tmp_path / "r.json"
    write_route(rp, route)
    for fmt in ("geojson", "gpx", "csv"):
        out = tmp_path / f"r.{fmt}"
        assert main(["export", "--scenario", str(tiny_arctic), "--route", str(rp), "--out", str(out),
                     "--format", fmt]) == 0
        assert out.stat().st_size > 100
