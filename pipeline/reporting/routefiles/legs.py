"""Navigational legs: the dense verified track thinned to loxodrome legs within a cross-track limit.

A ship's route (RTZ, GPX) is a list of waypoints joined by loxodromes (rhumb
lines), which are straight lines on the Mercator projection. The planner's
verified polyline has hundreds or thousands of vertices, and its straight
segments are straight in the scenario's projection, not loxodromes. So:

1. :func:`dense_track` samples the verified polyline (planning coordinates)
   at least every ``spacing`` and inserts the stations at their arc-length
   positions; every polyline vertex is kept.
2. :func:`thin_to_legs` keeps the mandatory points (start, stations, goal)
   and, between each consecutive pair, adds Douglas-Peucker points (the
   farthest track point from the leg, recursively; few, not provably the
   fewest) until every dense track point lies within ``tolerance`` metres of
   the loxodrome legs. Distances are measured on the ellipsoidal (WGS 84)
   Mercator plane, divided by the Mercator scale factor at the point
   (``k = sqrt(1 - e^2 sin^2 lat) / cos lat``): exact for the conformal
   projection to first order; at 1 NM from a leg at 75 N the error is below
   0.1 %, which the caller's margin covers.

Because the legs' end points lie on the track and every track point between
them is within the tolerance, each leg is also within the tolerance of the
track (the track's projection onto a leg covers the whole leg). So the two
are within the tolerance of each other both ways (Hausdorff distance).
Loxodromes are undefined at a pole: a track within :data:`POLE_MARGIN_DEG` of
one is refused.
"""
from __future__ import annotations

import numpy as np

from ...core.routes import RouteError

__all__ = ["dense_track", "thin_to_legs", "mercator", "POLE_MARGIN_DEG", "MAX_TRACK_POINTS"]

#: WGS 84 semi-major axis (m) and first eccentricity squared.
_A = 6378137.0
_E2 = 0.0066943799901413165
#: Loxodrome legs need a track at least this far (degrees) from either pole.
POLE_MARGIN_DEG = 0.5
#: At most this many dense track points (a route about ten times round the Earth at 0.5 NM limits).
MAX_TRACK_POINTS = 2_000_000


def dense_track(path: np.ndarray, n_stations: int, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """The polyline ``path`` (k, 2) sampled every ``spacing`` or closer, with ``n_stations`` stations.

    Stations sit at equal arc-length spacing from the first point to the last
    (the route format's measurement positions). Returns ``(points (m, 2),
    station_index (n_stations,))``, indices into ``points``; all of ``path``'s
    vertices are among ``points`` (repeated vertices once).
    """
    path = np.asarray(path, float).reshape(-1, 2)
    if len(path) == 1:
        path = np.vstack([path, path])
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    total = float(cum[-1])
    if not total > 0:       # a zero-length route: its two ends, every station at the start
        return path[[0, -1]], np.zeros(n_stations, int)
    counts = np.ceil(seg / spacing).astype(np.int64) if spacing > 0 else np.zeros(len(seg), np.int64)
    if counts.sum() > MAX_TRACK_POINTS:
        raise RouteError(f"sampling the route at its cross-track limit needs {counts.sum():.3g} points, more "
                         f"than {MAX_TRACK_POINTS:,}: raise vessel.portside_xtd_nm/starboard_xtd_nm or "
                         f"check the scenario's 'scale'")
    parts = [cum] + [cum[i] + ln * np.arange(1, n) / n for i, (ln, n) in enumerate(zip(seg, counts)) if n > 1]
    st = np.linspace(0.0, total, n_stations) if n_stations > 1 else np.zeros(n_stations)
    s = np.unique(np.concatenate(parts + [st]))
    # arc positions closer than round-off are one point (a station on a vertex)
    keep = np.concatenate([[True], np.diff(s) > 1e-12 * total])
    s = s[keep]
    # a vertex's position is the vertex itself (interpolation across a zero-length piece is ambiguous)
    idx = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1)
    t = np.where(seg[idx] > 0, (s - cum[idx]) / np.where(seg[idx] > 0, seg[idx], 1.0), 0.0)
    pts = np.where((t >= 1.0)[:, None], path[idx + 1],
                   path[idx] + np.clip(t, 0.0, 1.0)[:, None] * (path[idx + 1] - path[idx]))
    station = np.clip(np.searchsorted(s, st - 1e-12 * total), 0, len(s) - 1)
    return pts, station


def mercator(lonlat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """WGS 84 Mercator coordinates (n, 2) in metres and scale factors (n,) of a lon/lat track (n, 2).

    Longitudes are unwrapped along the track (a track crossing 180 degrees
    stays continuous) and centred on their mean.
    """
    ll = np.asarray(lonlat, float).reshape(-1, 2)
    lat = np.deg2rad(ll[:, 1])
    if np.any(np.abs(ll[:, 1]) > 90.0 - POLE_MARGIN_DEG):
        raise RouteError(f"the route passes within {POLE_MARGIN_DEG} degrees of a pole, where loxodrome "
                         f"legs are undefined: it cannot be written as navigational legs")
    lon = np.unwrap(np.deg2rad(ll[:, 0]))
    e = np.sqrt(_E2)
    s = np.sin(lat)
    x = _A * (lon - lon.mean())
    y = _A * (np.arctanh(s) - e * np.arctanh(e * s))
    k = np.sqrt(1.0 - _E2 * s * s) / np.cos(lat)
    return np.column_stack([x, y]), k


def _seg_dist(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Euclidean distance (n,) of points ``p`` (n, 2) from the segment ``a``-``b``."""
    d = b - a
    dd = float(d @ d)
    t = np.clip(((p - a) @ d) / dd, 0.0, 1.0) if dd > 0 else np.zeros(len(p))
    return np.linalg.norm(p - (a + t[:, None] * d), axis=1)


def thin_to_legs(lonlat: np.ndarray, mandatory: np.ndarray, tolerance: float) -> np.ndarray:
    """Indices (sorted) of the waypoints of ``lonlat`` (n, 2) whose loxodrome legs stay within
    ``tolerance`` metres of every track point; ``mandatory`` indices are always kept (with the
    first and the last point)."""
    xy, k = mercator(lonlat)
    n = len(xy)
    keep = np.zeros(n, bool)
    keep[np.asarray(mandatory, int)] = True
    keep[[0, n - 1]] = True
    fixed = np.flatnonzero(keep)
    for a, b in zip(fixed[:-1], fixed[1:]):
        stack = [(int(a), int(b))]
        while stack:
            i, j = stack.pop()
            if j - i < 2:
                continue
            d = _seg_dist(xy[i + 1:j], xy[i], xy[j]) / k[i + 1:j]
            m = int(np.argmax(d))
            if d[m] > tolerance:
                keep[i + 1 + m] = True
                stack += [(i, i + 1 + m), (i + 1 + m, j)]
    return np.flatnonzero(keep)
