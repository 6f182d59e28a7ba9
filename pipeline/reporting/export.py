"""Route export formats for GIS tools and ships' navigation software (lon/lat)."""
from __future__ import annotations

import numpy as np

from ..core.routes import RouteError
from ..core.scenario import Scenario

__all__ = ["route_to_geojson"]


def route_to_geojson(route: dict, scenario: Scenario) -> dict:
    """A route as a GeoJSON FeatureCollection in lon/lat (EPSG:4326).

    Planning coordinates are multiplied by ``scenario.scale`` and transformed
    from ``scenario.crs`` to lon/lat with pyproj. The path is one LineString
    feature; each measurement is a Point feature with its index. Raises
    :class:`RouteError` when the scenario has no CRS (a synthetic map).
    """
    if not scenario.crs:
        raise RouteError(f"scenario {scenario.name!r} has no 'crs': its routes have no geographic position")
    from pyproj import Transformer

    try:
        to_ll = Transformer.from_crs(scenario.crs, "EPSG:4326", always_xy=True)
    except Exception as exc:  # pyproj.exceptions.CRSError and friends
        raise RouteError(f"scenario {scenario.name!r}: key 'crs' = {scenario.crs!r}: not usable: {exc}") from None

    def lonlat(pts):
        with np.errstate(all="ignore"):
            p = np.asarray(pts, dtype=float).reshape(-1, 2) * scenario.scale
            lon, lat = to_ll.transform(p[:, 0], p[:, 1])
        if not (np.all(np.isfinite(lon)) and np.all(np.isfinite(lat))):
            raise RouteError(f"route of scenario {scenario.name!r} has points with no lon/lat "
                             f"(non-finite or outside the projection of {scenario.crs!r})")
        return [[float(a), float(b)] for a, b in zip(lon, lat)]

    props = {k: route.get(k) for k in ("scenario", "method", "length", "budget", "objective", "feasible", "status")}
    props["violations"] = list((route.get("verification") or {}).get("violations", []))
    props["length_km"] = float(route["length"]) * scenario.scale / 1000.0
    feats = [{"type": "Feature", "properties": props,
              "geometry": {"type": "LineString", "coordinates": lonlat(route["path"])}}]
    for i, c in enumerate(lonlat(route["measurements"])):
        feats.append({"type": "Feature", "properties": {"measurement": i},
                      "geometry": {"type": "Point", "coordinates": c}})
    return {"type": "FeatureCollection", "features": feats}
