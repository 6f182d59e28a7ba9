"""GeoJSON (RFC 7946, WGS 84 lon/lat) for a GIS: the route and its stations.

:func:`cruise_geojson` writes the cruise plan: the track as one LineString
(sampled densely, so a viewer that draws straight lon/lat segments follows
the ship) with the certified route properties, then one Point per station.
:func:`route_geojson` writes the route itself: its polyline vertices exactly
(planning coordinates through the scenario's CRS) and its measurements.
:func:`dumps` is strict JSON (``NaN``/``Infinity`` are refused).
"""
from __future__ import annotations

import json

from .geo import NM_M
from .plan import CruisePlan, iso_utc
from .verified import VerifiedRoute

__all__ = ["cruise_geojson", "route_geojson", "dumps"]


def dumps(obj, indent: int | None = None) -> str:
    """Strict JSON text (``ValueError`` on a non-finite number) ending in a newline."""
    return json.dumps(obj, indent=indent, allow_nan=False) + "\n"


def _plan_props(plan: CruisePlan) -> dict:
    s = plan.settings
    return {**plan.properties, "name": plan.name, "vessel": s.vessel_name, "track_nm": plan.length_nm,
            "track_km": plan.length_nm * NM_M / 1e3, "speed_knots": s.speed_knots, "departure": iso_utc(s.departure),
            "arrival": iso_utc(plan.arrival), "portside_xtd_nm": s.portside_xtd_nm,
            "starboard_xtd_nm": s.starboard_xtd_nm}


def cruise_geojson(plan: CruisePlan) -> dict:
    """FeatureCollection: the track LineString (certified properties), then one Point per station."""
    feats = [{"type": "Feature", "properties": _plan_props(plan),
              "geometry": {"type": "LineString", "coordinates": plan.track_lonlat.tolist()}}]
    for st in plan.stations:
        feats.append({"type": "Feature",
                      "properties": {"station": st.id, "measurement": st.index, "lat": st.lat, "lon": st.lon,
                                     "nm_from_start": st.nm, "km_from_start": st.nm * NM_M / 1e3, "eta": iso_utc(st.eta),
                                     "posterior_sd": st.posterior_sd},
                      "geometry": {"type": "Point", "coordinates": [st.lon, st.lat]}})
    return {"type": "FeatureCollection", "features": feats}


def route_geojson(verified: VerifiedRoute, lonlat, measurements) -> dict:
    """FeatureCollection of the route's polyline vertices (certified properties) and measurements.

    ``lonlat`` maps planning points to checked lon/lat (:func:`.geo.lonlat_transform`);
    ``measurements`` (n, 2) planning units.
    """
    path = verified.path if len(verified.path) != 1 else verified.path.repeat(2, axis=0)
    feats = [{"type": "Feature", "properties": dict(verified.properties),
              "geometry": {"type": "LineString", "coordinates": lonlat(path).tolist()}}]
    for i, c in enumerate(lonlat(measurements).tolist() if len(measurements) else []):
        feats.append({"type": "Feature", "properties": {"measurement": i},
                      "geometry": {"type": "Point", "coordinates": c}})
    return {"type": "FeatureCollection", "features": feats}
