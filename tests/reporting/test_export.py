"""Cruise-plan files: GPX (schema, gpxpy, GDAL), KML, GeoJSON, station schedule (CSV, LaTeX); the plan itself."""
from __future__ import annotations

import csv
import io
import json
import shutil
import subprocess
import xml.etree.ElementTree as ET
from datetime import datetime, timedelta, timezone

import numpy as np
import pytest

from tests.reporting.helpers import schema
from pipeline.core.routes import RouteError
from pipeline.reporting.export import (FORMATS, CruiseSettings, cruise_plan, describe_files, render,
                                       verify_for_export, write_route_files)
from pipeline.reporting.routefiles.geo import NM_M
from pipeline.reporting.routefiles.schedule import SCHEDULE_COLUMNS, degrees_minutes

T0 = datetime(2024, 8, 20, 6, tzinfo=timezone.utc)


def settings(speed=10.0, name="RV Test"):
    return CruiseSettings.make(speed, "2024-08-20T06:00:00Z", name, 0.5, 0.5)


@pytest.fixture
def plan(route_and_scenario):
    return cruise_plan(verify_for_export(*route_and_scenario), settings())


def test_cruise_plan_stations_eta_and_distance(plan, route_and_scenario):
    route, sc = route_and_scenario
    st = plan.stations
    assert len(st) == sc.n_measurements and st[0].nm == 0.0 and st[0].eta == T0
    assert [s.id for s in st[:2]] == ["S001", "S002"]
    assert plan.length_nm == pytest.approx(st[-1].nm)
    # geodesic vs projected length: within the stereographic scale error (a few %)
    assert plan.length_nm * NM_M == pytest.approx(route["length"] * sc.scale, rel=0.05)
    assert abs((st[-1].eta - (T0 + timedelta(hours=st[-1].nm / 10.0))).total_seconds()) <= 0.5
    assert st[-1].eta.microsecond == 0 and np.all(np.diff([s.nm for s in st]) > 0)
    # stations are the verified measurements
    from pipeline.reporting.routefiles.geo import lonlat_transform

    ll = lonlat_transform(sc)(route["measurements"])
    np.testing.assert_allclose([[s.lon, s.lat] for s in st], ll, atol=1e-9)
    # posterior sd below the prior everywhere, lowest where stations crowd
    sd = np.array([s.posterior_sd for s in st])
    assert np.all(sd > 0) and np.all(sd < plan.prior_sd)
    with pytest.raises(RouteError, match="speed"):
        CruiseSettings.make(0.0, "2024-08-20T06:00:00Z", "x", 0.5, 0.5)
    with pytest.raises(RouteError, match="ISO 8601"):
        CruiseSettings.make(5.0, "tomorrow", "x", 0.5, 0.5)
    with pytest.raises(TypeError, match="VerifiedRoute"):
        cruise_plan(route, settings())


@pytest.mark.parametrize("speed,departure", [(1e-9, "2024-08-20T06:00:00Z"), (10.0, "9999-12-31T23:00:00Z")])
def test_a_schedule_past_the_calendar_names_departure_and_speed(route_and_scenario, speed, departure):
    # before: "OverflowError: date value out of range", which the command line blamed on the kernel
    s = CruiseSettings.make(speed, departure, "x", 0.5, 0.5)
    with pytest.raises(RouteError, match=r"schedule ends after the year 9999: .* kn \(vessel.speed_knots\) "
                                         r".* from arctic_plan.departure"):
        cruise_plan(verify_for_export(*route_and_scenario), s)


def test_gpx_schema_valid_opencpn_extensions_gpxpy_and_gdal(plan, tmp_path):
    gpxpy = pytest.importorskip("gpxpy")
    text = render(plan, "gpx")
    schema("gpx_1_1.xsd").validate(text)
    root = ET.fromstring(text)
    ns = {"g": "http://www.topografix.com/GPX/1/1", "o": "http://www.opencpn.org"}
    ext = root.find("g:rte/g:extensions", ns)
    assert float(ext.find("o:planned_speed", ns).text) == 10.0
    assert ext.find("o:planned_departure", ns).text == "2024-08-20T06:00:00Z"
    assert 'xmlns:opencpn="http://www.opencpn.org"' in text      # the prefix OpenCPN matches literally
    g = gpxpy.parse(text)
    assert g.version == "1.1" and len(g.routes) == 1 and len(g.waypoints) == len(plan.stations)
    pts = g.routes[0].points
    assert [p.name for p in pts] == [w.name for w in plan.waypoints]
    assert [p.time for p in pts] == [w.eta for w in plan.waypoints]
    np.testing.assert_allclose([[p.latitude, p.longitude] for p in pts],
                               [[w.lat, w.lon] for w in plan.waypoints], atol=1e-9)
    assert g.waypoints[0].time == T0 and "posterior sd" in g.waypoints[0].description
    p = tmp_path / "r.gpx"
    p.write_text(text)
    pyogrio = pytest.importorskip("pyogrio")          # GDAL's GPX driver
    layers = {name for name, _ in pyogrio.list_layers(p)}
    assert {"waypoints", "routes", "route_points"} <= layers
    assert pyogrio.read_info(p, layer="waypoints", force_feature_count=True)["features"] == len(plan.stations)
    assert pyogrio.read_info(p, layer="route_points", force_feature_count=True)["features"] == len(plan.waypoints)


def test_kml_reads_back(plan, tmp_path):
    text = render(plan, "kml")
    root = ET.fromstring(text.encode("utf-8"))
    ns = {"k": "http://www.opengis.net/kml/2.2"}
    folders = {f.find("k:name", ns).text: f for f in root.iter("{http://www.opengis.net/kml/2.2}Folder")}
    coords = folders["route"].find(".//k:LineString/k:coordinates", ns).text.split()
    line = np.array([[float(v) for v in c.split(",")[:2]] for c in coords])
    np.testing.assert_allclose(line, plan.track_lonlat, atol=1e-9)
    marks = folders["stations"].findall("k:Placemark", ns)
    assert [m.find("k:name", ns).text for m in marks] == [s.id for s in plan.stations]
    for m, s in zip(marks, plan.stations):
        data = {d.get("name"): d.find("k:value", ns).text for d in m.iter("{http://www.opengis.net/kml/2.2}Data")}
        assert data["eta_utc"] == m.find("k:TimeStamp/k:when", ns).text == s.eta.strftime("%Y-%m-%dT%H:%M:%SZ")
        assert float(data["posterior_sd"]) == pytest.approx(s.posterior_sd, rel=1e-5)
        lon, lat = (float(v) for v in m.find(".//k:Point/k:coordinates", ns).text.split(",")[:2])
        assert abs(lon - s.lon) < 1e-9 and abs(lat - s.lat) < 1e-9
    p = tmp_path / "r.kml"
    p.write_text(text)
    pyogrio = pytest.importorskip("pyogrio")          # GDAL's KML drivers (QGIS reads it the same way)
    assert {name for name, _ in pyogrio.list_layers(p)} == {"route", "stations"}
    info = pyogrio.read_info(p, layer="stations", force_feature_count=True)
    assert info["features"] == len(plan.stations) and "posterior_sd" in list(info["fields"])


def test_kml_names_the_vessel_like_the_gpx(route_and_scenario):
    # before: vessel.name was in every GPX station description and nowhere in the KML
    name = "RV <Polar> & 'Co'"
    plan = cruise_plan(verify_for_export(*route_and_scenario), settings(name=name))
    text = render(plan, "kml")
    assert "RV &lt;Polar&gt; &amp; 'Co'" in text and name not in text        # XML-escaped, as in the GPX
    root = ET.fromstring(text.encode("utf-8"))
    ns = {"k": "http://www.opengis.net/kml/2.2"}
    assert root.find("k:Document/k:description", ns).text.startswith(f"{name}: verified against scenario")
    marks = [m for m in root.iter("{http://www.opengis.net/kml/2.2}Placemark") if m.find("k:Point", ns) is not None]
    assert len(marks) == len(plan.stations)
    for m, st in zip(marks, plan.stations):
        assert m.find("k:description", ns).text.startswith(f"station {st.id} ({name}), ETA ")
    gpx = ET.fromstring(render(plan, "gpx").encode("utf-8"))
    wpt = gpx.findall("{http://www.topografix.com/GPX/1/1}wpt")
    assert len(wpt) == len(marks) and all(f"({name})" in w.find("{http://www.topografix.com/GPX/1/1}desc").text
                                          for w in wpt)


def _strict(text):
    def refuse(c):
        raise ValueError(f"non-standard JSON constant {c}")
    return json.loads(text, parse_constant=refuse)


def test_geojson_strict_and_gdal(plan, tmp_path):
    text = render(plan, "geojson")
    gj = _strict(text)
    line, pts = gj["features"][0], gj["features"][1:]
    assert line["geometry"]["type"] == "LineString" and len(pts) == len(plan.stations)
    assert set(pts[3]["properties"]) == {"station", "measurement", "lat", "lon", "nm_from_start", "km_from_start",
                                         "eta", "posterior_sd"}
    assert line["properties"]["feasible"] is True and "status" not in line["properties"]
    pyogrio = pytest.importorskip("pyogrio")
    p = tmp_path / "r.geojson"
    p.write_text(text)
    assert pyogrio.read_info(p)["features"] == len(plan.stations) + 1


def test_schedule_csv_columns_and_values(plan):
    rows = list(csv.DictReader(io.StringIO(render(plan, "csv"))))
    assert tuple(rows[0]) == SCHEDULE_COLUMNS and len(rows) == len(plan.stations)
    for r, s in zip(rows, plan.stations):
        assert r["station"] == s.id and datetime.fromisoformat(r["arrival_utc"].replace("Z", "+00:00")) == s.eta
        # degrees-decimal minutes agree with the decimal degrees
        for key, axis, hemis in (("lat_dm", "lat", "NS"), ("lon_dm", "lon", "EW")):
            d, rest = r[key].split("°")
            value = (int(d) + float(rest[:-2]) / 60.0) * (1 if rest[-1] == hemis[0] else -1)
            assert abs(value - float(r[axis])) <= 1e-3 / 60 + 1e-6
    cum = np.array([float(r["cumulative_nm"]) for r in rows])
    legs = np.array([float(r["leg_nm"]) for r in rows])
    np.testing.assert_allclose(np.cumsum(legs), cum, atol=2e-3 * len(rows))
    hours = np.array([float(r["transit_h"]) for r in rows])
    np.testing.assert_allclose(hours[1:], legs[1:] / 10.0, atol=1e-3)     # at 10 kn, whole-second ETAs
    assert {r["speed_kn"] for r in rows} == {"10"}


@pytest.mark.parametrize("value,axis,expected", [
    (74.3, "lat", (74, 18.0, "N")), (-80.0, "lon", (80, 0.0, "W")), (74.99999999, "lat", (75, 0.0, "N")),
    (-45.123456, "lat", (45, 7.407, "S")), (-1e-9, "lat", (0, 0.0, "N")), (5.5, "lon", (5, 30.0, "E"))])
def test_degrees_minutes(value, axis, expected):
    assert degrees_minutes(value, axis) == expected


def test_latex_station_table(plan, tmp_path):
    tex = render(plan, "tex")
    body = [ln for ln in tex.splitlines() if ln.startswith("S0")]
    assert len(body) == len(plan.stations) and all(ln.count("&") == 7 and ln.endswith(r"\\") for ln in body)
    for token in (r"\begin{longtable}", r"\toprule", r"\midrule", r"\bottomrule", r"\end{longtable}"):
        assert tex.count(token) >= 1
    import re

    cells = [ln.split(" & ") for ln in body]
    assert all(re.fullmatch(r"\$\d{2}\^\\circ\d{2}\.\d{3}'\$\\,[NS]", c[1]) for c in cells)    # degrees in math mode
    assert all(re.fullmatch(r"\$\d{3}\^\\circ\d{2}\.\d{3}'\$\\,[EW]", c[2]) for c in cells)
    assert "tiny\\_arctic" in tex and "tiny_arctic" not in tex          # underscores escaped
    if shutil.which("pdflatex") is None:
        pytest.skip("pdflatex not installed: structure checked, compilation not")
    (tmp_path / "table.tex").write_text(tex)
    (tmp_path / "doc.tex").write_text("\\documentclass{article}\n\\usepackage{booktabs,longtable}\n"
                                      "\\begin{document}\n\\input{table.tex}\n\\end{document}\n")
    proc = subprocess.run(["pdflatex", "-interaction=nonstopmode", "-halt-on-error", "doc.tex"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout[-2000:]
    assert (tmp_path / "doc.pdf").stat().st_size > 1000
    assert "Overfull \\hbox" not in (tmp_path / "doc.log").read_text(errors="replace")   # fits the page


def test_write_route_files_and_describe(route_and_scenario, tmp_path):
    verified = verify_for_export(*route_and_scenario)
    paths = write_route_files(verified, settings(), tmp_path / "cruise" / "tiny__graph")
    assert [p.suffix for p in paths] == [f.suffix for f in FORMATS.values()]
    assert all(p.stat().st_size > 100 for p in paths)
    rows = describe_files(paths + [tmp_path / "maps.nc"])
    assert [r[0] for r in rows[:-1]] == [str(p) for p in paths]
    purposes = " ".join(r[2] for r in rows)
    for who in ("ECDIS", "OpenCPN", "Google Earth", "GIS", "cruise office", "proposal"):
        assert who in purposes
    with pytest.raises(RouteError, match="not a cruise-plan file"):
        describe_files([tmp_path / "x.docx"])


def test_cruise_files_doc_lists_every_format():
    from pipeline.core.paths import PROJECT_ROOT

    doc = (PROJECT_ROOT / "docs" / "cruise_files.md").read_text()
    for suffix in [f.suffix for f in FORMATS.values()] + [".nc"]:
        assert f"| `{suffix}` |" in doc, suffix
    for who in ("ECDIS", "OpenCPN", "Google Earth", "GIS", "proposal", "cruise office"):
        assert who in doc
