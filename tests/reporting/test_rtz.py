"""RTZ 1.2: schema-valid, read back to the plan's positions and times, legs within the cross-track limit."""
from __future__ import annotations

import xml.etree.ElementTree as ET
from datetime import datetime

import numpy as np
import pytest

from tests.reporting.helpers import schema
from pipeline.reporting.export import CruiseSettings, cruise_plan, render, verify_for_export
from pipeline.reporting.routefiles.geo import NM_M, lonlat_transform
from pipeline.reporting.routefiles.legs import dense_track

NS = {"r": "http://www.cirm.org/RTZ/1/2"}


def settings(xtd=0.5, starboard=None, speed=12.0):
    return CruiseSettings.make(speed, "2024-08-20T06:00:00Z", "RV Test & Co <1>", xtd, starboard or xtd)


def read_rtz(text: str) -> dict:
    """An independent reader: waypoints (id, name, lat, lon), legs, the calculated schedule."""
    root = ET.fromstring(text)
    wps = []
    for w in root.find("r:waypoints", NS).findall("r:waypoint", NS):
        pos = w.find("r:position", NS)
        leg = w.find("r:leg", NS)
        wps.append({"id": int(w.get("id")), "name": w.get("name"), "lat": float(pos.get("lat")),
                    "lon": float(pos.get("lon")), "leg": None if leg is None else dict(leg.attrib)})
    times = {}
    for e in root.find("r:schedules/r:schedule/r:calculated", NS).findall("r:scheduleElement", NS):
        t = e.get("eta") or e.get("etd")
        times[int(e.get("waypointId"))] = datetime.fromisoformat(t.replace("Z", "+00:00"))
    return {"info": dict(root.find("r:routeInfo", NS).attrib), "waypoints": wps, "times": times}


@pytest.fixture(scope="module")
def wiggly_plan(wiggly):
    route, sc = wiggly
    return cruise_plan(verify_for_export(route, sc), settings())


def test_rtz_schema_valid_and_read_back(wiggly_plan, route_and_scenario):
    xsd = schema("rtz_1_2.xsd")
    for plan in (wiggly_plan, cruise_plan(verify_for_export(*route_and_scenario), settings(0.3, 1.2))):
        text = render(plan, "rtz")
        xsd.validate(text)
        back = read_rtz(text)
        wps = back["waypoints"]
        assert [w["id"] for w in wps] == list(range(1, len(plan.waypoints) + 1))
        assert len({w["name"] for w in wps}) == len(wps)            # unique names
        np.testing.assert_allclose([[w["lat"], w["lon"]] for w in wps],
                                   [[w.lat, w.lon] for w in plan.waypoints], atol=1e-6, rtol=0)
        assert [back["times"][w.id] for w in plan.waypoints] == [w.eta for w in plan.waypoints]
        # every station is a waypoint, at the station's position and ETA
        by_name = {w["name"]: w for w in wps}
        for st in plan.stations:
            w = by_name[st.id]
            assert abs(w["lat"] - st.lat) <= 1e-6 and abs(w["lon"] - st.lon) <= 1e-6
            assert back["times"][w["id"]] == st.eta
        assert wps[0]["leg"] is None and all(w["leg"]["geometryType"] == "Loxodrome" for w in wps[1:])
        s = plan.settings
        assert {float(w["leg"]["portsideXTD"]) for w in wps[1:]} == {s.portside_xtd_nm}
        assert {float(w["leg"]["starboardXTD"]) for w in wps[1:]} == {s.starboard_xtd_nm}
        info = back["info"]
        assert info["vesselName"] == "RV Test & Co <1>"
        assert info["validityPeriodStart"] == "2024-08-20T06:00:00Z"
        assert datetime.fromisoformat(info["validityPeriodStop"].replace("Z", "+00:00")) == plan.stations[-1].eta
        assert "verified against scenario" in info["routeStatus"]


def _ecef(lonlat: np.ndarray) -> np.ndarray:
    from pyproj import Transformer

    t = Transformer.from_crs("EPSG:4326", "EPSG:4978", always_xy=True)
    return np.column_stack(t.transform(lonlat[:, 0], lonlat[:, 1], np.zeros(len(lonlat))))


def _loxodrome_samples(wps: list, step_m: float = 10.0) -> np.ndarray:
    """Points every ``step_m`` or closer along the loxodrome legs between consecutive waypoints
    (straight lines on pyproj's WGS 84 Mercator), lon/lat (n, 2)."""
    from pyproj import Geod, Transformer

    geod = Geod(ellps="WGS84")
    out = []
    for a, b in zip(wps[:-1], wps[1:]):
        merc = Transformer.from_crs("EPSG:4326", f"+proj=merc +lon_0={a['lon']} +ellps=WGS84", always_xy=True)
        xa, ya = merc.transform(a["lon"], a["lat"])
        xb, yb = merc.transform(b["lon"], b["lat"])
        n = max(2, int(np.ceil(geod.inv(a["lon"], a["lat"], b["lon"], b["lat"])[2] / step_m)) + 1)
        t = np.linspace(0.0, 1.0, n)
        lon, lat = merc.transform(xa + t * (xb - xa), ya + t * (yb - ya), direction="INVERSE")
        out.append(np.column_stack([lon, lat]))
    return np.vstack(out)


def _hausdorff_parts(route, sc, wps) -> tuple[float, float]:
    """Largest distance (m) of the verified polyline from the RTZ legs, and of the legs from the polyline.

    The polyline: its vertices and its straight (planning-projection) segments sampled every 10 m."""
    from scipy.spatial import cKDTree

    ll = lonlat_transform(sc)
    poly = ll(dense_track(np.asarray(route["path"]), 0, 10.0 / sc.scale)[0])
    legs = _loxodrome_samples(wps)
    p_e, l_e = _ecef(poly), _ecef(legs)
    return float(cKDTree(l_e).query(p_e)[0].max()), float(cKDTree(p_e).query(l_e)[0].max())


@pytest.mark.parametrize("xtd", [0.3, 1.0])
def test_rtz_legs_within_cross_track_limit_of_verified_polyline(wiggly, route_and_scenario, xtd):
    for route, sc in (wiggly, route_and_scenario):
        plan = cruise_plan(verify_for_export(route, sc), settings(xtd, 2.0))
        wps = read_rtz(render(plan, "rtz"))["waypoints"]
        poly_to_legs, legs_to_poly = _hausdorff_parts(route, sc, wps)
        limit = xtd * NM_M                       # the smaller of the two limits
        assert poly_to_legs <= limit and legs_to_poly <= limit, (poly_to_legs, legs_to_poly, limit)
        assert len(wps) < len(route["path"]) + sc.n_measurements     # thinned, not every vertex


def test_cross_track_check_fails_without_turning_points(wiggly):
    """The check above can fail: the stations alone (no turning points) leave the curvy route."""
    route, sc = wiggly
    plan = cruise_plan(verify_for_export(route, sc), settings(0.5))
    stations = [{"lat": s.lat, "lon": s.lon} for s in plan.stations]
    assert _hausdorff_parts(route, sc, stations)[0] > 10 * 0.5 * NM_M


def test_thinning_keeps_few_waypoints_on_a_straight_route(route_and_scenario):
    route, sc = route_and_scenario
    plan = cruise_plan(verify_for_export(route, sc), settings(5.0))
    turns = [w for w in plan.waypoints if w.station is None]
    assert len(plan.waypoints) == len(plan.stations) + len(turns)
    assert len(turns) <= 2 * len(route["path"])          # a graph route: a few turns per edge at most
