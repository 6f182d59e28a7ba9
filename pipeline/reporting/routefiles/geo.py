"""Positions for route files: planning coordinates to WGS 84 lon/lat, checked, and nautical units.

:func:`lonlat_transform` maps planning coordinates (multiplied by the
scenario's ``scale``, then from its ``crs``) to longitude/latitude in degrees
and refuses positions no chart can hold: non-finite values, latitudes outside
[-90, 90], and points where the projection distorts lengths more than
:data:`MAX_SCALE_DISTORTION`-fold (its point scale factor from pyproj), such
as the far side of a polar stereographic projection that an absurd ``scale``
reaches. Longitudes are normalised to [-180, 180).
"""
from __future__ import annotations

import numpy as np

from ...core.routes import RouteError
from ...core.scenario import Scenario

__all__ = ["PositionError", "lonlat_transform", "normalise_lon", "NM_M", "MAX_SCALE_DISTORTION", "geodesic_nm"]

#: One international nautical mile in metres.
NM_M = 1852.0
#: Largest accepted point scale factor of the scenario's projection (and smallest 1 / it).
MAX_SCALE_DISTORTION = 10.0


class PositionError(RouteError):
    """A route position that has no valid latitude/longitude; the message names the keys and the rule."""


def normalise_lon(lon) -> np.ndarray:
    """Longitudes (degrees) wrapped into [-180, 180)."""
    return (np.asarray(lon, float) + 180.0) % 360.0 - 180.0


def _distortion(crs, lon: np.ndarray, lat: np.ndarray) -> np.ndarray:
    """Largest of k and 1/k over the meridional and parallel scale factors (n,) of a projected CRS."""
    from pyproj import Proj

    with np.errstate(all="ignore"):
        f = Proj(crs).get_factors(lon, lat, errcheck=False)
        k = np.column_stack([np.asarray(f.meridional_scale, float), np.asarray(f.parallel_scale, float)])
        return np.where(np.isfinite(k) & (k > 0), np.maximum(k, 1.0 / k), np.inf).max(axis=1)


def lonlat_transform(scenario: Scenario):
    """A function mapping planning points (n, 2) to checked lon/lat (n, 2) degrees for ``scenario``.

    Raises :class:`~pipeline.core.routes.RouteError` when the scenario has no CRS or an unusable one,
    and (from the returned function) :class:`PositionError` for positions
    outside the rules of the module docstring.
    """
    if not scenario.crs:
        raise RouteError(f"scenario {scenario.name!r} has no 'crs': its routes have no geographic position")
    from pyproj import CRS, Transformer

    try:
        crs = CRS.from_user_input(scenario.crs)
        to_ll = Transformer.from_crs(crs, "EPSG:4326", always_xy=True)
    except Exception as exc:  # pyproj.exceptions.CRSError and friends
        raise RouteError(f"scenario {scenario.name!r}: key 'crs' = {scenario.crs!r}: not usable: {exc}") from None
    where = f"scenario {scenario.name!r} (keys 'crs' = {scenario.crs!r}, 'scale' = {scenario.scale!r})"

    def lonlat(pts) -> np.ndarray:
        with np.errstate(all="ignore"):
            p = np.asarray(pts, dtype=float).reshape(-1, 2) * scenario.scale
            lon, lat = (np.asarray(a, float) for a in to_ll.transform(p[:, 0], p[:, 1]))
        if not (np.all(np.isfinite(lon)) and np.all(np.isfinite(lat))):
            raise PositionError(f"route of {where} has points with no lon/lat "
                                f"(non-finite or outside the projection)")
        bad = np.flatnonzero(np.abs(lat) > 90.0)
        if bad.size:
            i = bad[0]
            raise PositionError(f"route of {where}: point {i} maps to latitude {lat[i]:.6g}, outside [-90, 90]")
        if crs.is_projected:
            dist = _distortion(crs, lon, lat)
            bad = np.flatnonzero(dist > MAX_SCALE_DISTORTION)
            if bad.size:
                i = bad[0]
                raise PositionError(
                    f"route of {where}: point {i} maps to lat {lat[i]:.6f}, lon {lon[i]:.6f}, where the "
                    f"projection distorts lengths {dist[i]:.3g}-fold (more than {MAX_SCALE_DISTORTION:g}-fold): "
                    f"not a position the route can have; check 'scale' and 'crs'")
        return np.column_stack([normalise_lon(lon), lat])

    return lonlat


def geodesic_nm(lonlat: np.ndarray) -> np.ndarray:
    """Cumulative WGS 84 geodesic distance (n,) in nautical miles along a lon/lat polyline (n, 2)."""
    from pyproj import Geod

    ll = np.asarray(lonlat, float).reshape(-1, 2)
    if len(ll) < 2:
        return np.zeros(len(ll))
    seg = np.asarray(Geod(ellps="WGS84").line_lengths(ll[:, 0], ll[:, 1]), float).reshape(-1)
    return np.concatenate([[0.0], np.cumsum(seg)]) / NM_M
