"""Route export formats for GIS tools and ships' navigation software (lon/lat, WGS 84).

:func:`cruise_plan` turns a route file into a cruise plan: the route in
lon/lat and one station per measurement with its index, position, distance
from the start along the route (geodesic, km) and estimated time of arrival
for a ship at constant speed from a departure time. The plan is written as
GeoJSON (:func:`cruise_geojson`), GPX 1.1 (:func:`cruise_gpx`, a route plus
its stations as waypoints) or a CSV station list (:func:`cruise_csv`);
:func:`export_route` picks the format by name. Coordinates go back through
the scenario's CRS and scale.
"""
from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from datetime import datetime, timedelta, timezone

import numpy as np

from ..core.routes import RouteError
from ..core.scenario import Scenario

__all__ = ["route_to_geojson", "CruisePlan", "cruise_plan", "cruise_geojson", "cruise_gpx", "cruise_csv",
           "export_route", "EXPORT_FORMATS", "parse_departure", "KNOT_KMH"]

#: One knot in km/h.
KNOT_KMH = 1.852
#: Format name -> file suffix.
EXPORT_FORMATS = {"geojson": ".geojson", "gpx": ".gpx", "csv": ".csv"}


def _to_lonlat(scenario: Scenario):
    if not scenario.crs:
        raise RouteError(f"scenario {scenario.name!r} has no 'crs': its routes have no geographic position")
    from pyproj import Transformer

    try:
        to_ll = Transformer.from_crs(scenario.crs, "EPSG:4326", always_xy=True)
    except Exception as exc:  # pyproj.exceptions.CRSError and friends
        raise RouteError(f"scenario {scenario.name!r}: key 'crs' = {scenario.crs!r}: not usable: {exc}") from None

    def lonlat(pts) -> np.ndarray:
        with np.errstate(all="ignore"):
            p = np.asarray(pts, dtype=float).reshape(-1, 2) * scenario.scale
            lon, lat = to_ll.transform(p[:, 0], p[:, 1])
        if not (np.all(np.isfinite(lon)) and np.all(np.isfinite(lat))):
            raise RouteError(f"route of scenario {scenario.name!r} has points with no lon/lat "
                             f"(non-finite or outside the projection of {scenario.crs!r})")
        return np.column_stack([lon, lat])

    return lonlat


def route_to_geojson(route: dict, scenario: Scenario) -> dict:
    """A route as a GeoJSON FeatureCollection in lon/lat (EPSG:4326).

    Planning coordinates are multiplied by ``scenario.scale`` and transformed
    from ``scenario.crs`` to lon/lat with pyproj. The path is one LineString
    feature; each measurement is a Point feature with its index. Raises
    :class:`~pipeline.core.routes.RouteError` when the scenario has no CRS (a synthetic map).
    """
    lonlat = _to_lonlat(scenario)
    props = {k: route.get(k) for k in ("scenario", "method", "length", "budget", "objective", "feasible", "status")}
    props["violations"] = list((route.get("verification") or {}).get("violations", []))
    props["length_km"] = float(route["length"]) * scenario.scale / 1000.0
    feats = [{"type": "Feature", "properties": props,
              "geometry": {"type": "LineString", "coordinates": lonlat(route["path"]).tolist()}}]
    for i, c in enumerate(lonlat(route["measurements"]).tolist()):
        feats.append({"type": "Feature", "properties": {"measurement": i},
                      "geometry": {"type": "Point", "coordinates": c}})
    return {"type": "FeatureCollection", "features": feats}


def parse_departure(departure) -> datetime:
    """A departure time (ISO 8601 string or datetime) as an aware UTC datetime."""
    if isinstance(departure, datetime):
        t = departure
    else:
        try:
            t = datetime.fromisoformat(str(departure).replace("Z", "+00:00"))
        except ValueError:
            raise RouteError(f"departure {departure!r} is not an ISO 8601 time such as 2024-08-20T00:00:00Z") from None
    return (t if t.tzinfo else t.replace(tzinfo=timezone.utc)).astimezone(timezone.utc)


@dataclass
class CruisePlan:
    """A route in lon/lat with its stations (see the module docstring)."""

    name: str
    method: str
    path_lonlat: np.ndarray        # (k, 2) lon, lat
    stations: list                 # dicts: index, lat, lon, km, eta (aware datetime)
    length_km: float               # geodesic length of the route
    speed_knots: float
    departure: datetime
    properties: dict


def _iso(t: datetime) -> str:
    return t.astimezone(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def cruise_plan(route: dict, scenario: Scenario, *, speed_knots: float, departure) -> CruisePlan:
    """The cruise plan of ``route`` for a ship at ``speed_knots`` leaving at ``departure`` (UTC).

    Distances are geodesic on WGS 84 along the route's polyline (pyproj.Geod);
    each station (measurement) sits at its arc-length position along the
    route, which the route format defines (equal spacing, first at the start,
    last at the goal). ETAs are rounded to whole seconds.
    """
    from pyproj import Geod

    if not speed_knots or float(speed_knots) <= 0:
        raise RouteError(f"ship speed must be > 0 knots, got {speed_knots!r}")
    lonlat = _to_lonlat(scenario)
    path = np.asarray(route["path"], float)
    meas = np.asarray(route["measurements"], float)
    ll = lonlat(path)
    geod = Geod(ellps="WGS84")
    seg_km = np.asarray(geod.line_lengths(ll[:, 0], ll[:, 1]) if len(ll) > 1 else [], float) / 1000.0
    seg_plan = np.linalg.norm(np.diff(path, axis=0), axis=1)
    cum_plan = np.concatenate([[0.0], np.cumsum(seg_plan)])
    cum_km = np.concatenate([[0.0], np.cumsum(seg_km)])
    n = len(meas)
    s = np.linspace(0.0, cum_plan[-1], n) if n > 1 else np.zeros(n)
    km = np.interp(s, cum_plan, cum_km)
    t0 = parse_departure(departure)
    kmh = float(speed_knots) * KNOT_KMH
    mll = lonlat(meas)
    stations = [{"index": i, "lat": float(mll[i, 1]), "lon": float(mll[i, 0]), "km": float(km[i]),
                 "eta": t0 + timedelta(seconds=round(3600.0 * float(km[i]) / kmh))} for i in range(n)]
    props = {k: route.get(k) for k in ("scenario", "method", "budget", "objective", "feasible", "status")}
    props["violations"] = list((route.get("verification") or {}).get("violations", []))
    return CruisePlan(name=f"{route.get('scenario', scenario.name)} {route.get('method', '')}".strip(),
                      method=str(route.get("method", "")), path_lonlat=ll, stations=stations,
                      length_km=float(cum_km[-1]), speed_knots=float(speed_knots), departure=t0,
                      properties=props)


def cruise_geojson(plan: CruisePlan) -> dict:
    """GeoJSON FeatureCollection: the route LineString, then one Point per station."""
    props = {**plan.properties, "name": plan.name, "length_km": plan.length_km,
             "speed_knots": plan.speed_knots, "departure": _iso(plan.departure),
             "arrival": _iso(plan.stations[-1]["eta"]) if plan.stations else None}
    feats = [{"type": "Feature", "properties": props,
              "geometry": {"type": "LineString", "coordinates": plan.path_lonlat.tolist()}}]
    for st in plan.stations:
        feats.append({"type": "Feature",
                      "properties": {"station": st["index"], "lat": st["lat"], "lon": st["lon"],
                                     "km_from_start": st["km"], "eta": _iso(st["eta"])},
                      "geometry": {"type": "Point", "coordinates": [st["lon"], st["lat"]]}})
    return {"type": "FeatureCollection", "features": feats}


def cruise_gpx(plan: CruisePlan, *, route_tolerance_deg: float = 0.01) -> str:
    """GPX 1.1 text: the stations as waypoints (name, time = ETA) and one route (``rte``).

    The route's points are the polyline simplified to ``route_tolerance_deg``
    (Douglas-Peucker in lon/lat, ends kept) so that navigation software gets
    tens of points rather than thousands.
    """
    import gpxpy.gpx
    import shapely

    g = gpxpy.gpx.GPX()
    g.creator = "ipp-pipeline"
    g.name = plan.name
    g.description = (f"{plan.length_km:.1f} km at {plan.speed_knots:g} kn, departure "
                     f"{_iso(plan.departure)}")
    for st in plan.stations:
        w = gpxpy.gpx.GPXWaypoint(latitude=st["lat"], longitude=st["lon"], time=st["eta"],
                                  name=f"S{st['index']:03d}",
                                  description=f"station {st['index']}, {st['km']:.1f} km from start")
        g.waypoints.append(w)
    rte = gpxpy.gpx.GPXRoute(name=plan.name, description=g.description)
    line = shapely.LineString(plan.path_lonlat) if len(plan.path_lonlat) > 1 else None
    pts = np.asarray(line.simplify(route_tolerance_deg).coords) if line is not None else plan.path_lonlat
    for i, (lon, lat) in enumerate(pts):
        rte.points.append(gpxpy.gpx.GPXRoutePoint(latitude=float(lat), longitude=float(lon), name=f"R{i:03d}"))
    g.routes.append(rte)
    return g.to_xml(version="1.1")


def cruise_csv(plan: CruisePlan) -> str:
    """CSV station list: index, lat, lon, km_from_start, eta_utc (ISO 8601)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["index", "lat", "lon", "km_from_start", "eta_utc"])
    for st in plan.stations:
        w.writerow([st["index"], f"{st['lat']:.6f}", f"{st['lon']:.6f}", f"{st['km']:.3f}", _iso(st["eta"])])
    return buf.getvalue()


def export_route(route: dict, scenario: Scenario, fmt: str, *, speed_knots: float, departure) -> str:
    """The cruise-plan text of ``route`` in format ``fmt`` (``geojson``, ``gpx`` or ``csv``)."""
    import json

    if fmt not in EXPORT_FORMATS:
        raise RouteError(f"unknown export format {fmt!r}; choose one of {sorted(EXPORT_FORMATS)}")
    plan = cruise_plan(route, scenario, speed_knots=speed_knots, departure=departure)
    if fmt == "geojson":
        return json.dumps(cruise_geojson(plan), indent=1) + "\n"
    if fmt == "gpx":
        return cruise_gpx(plan)
    return cruise_csv(plan)
