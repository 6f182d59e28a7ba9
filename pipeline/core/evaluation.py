"""The one evaluator and the route verifier.

Measurement model: a ship at constant speed sampling at a constant rate, so the
``n`` measurements lie equally spaced by arc length along the whole route,
the first at the start and the last at the goal. ``n`` is the scenario's fixed
``n_measurements``, or with underway sampling (``measurement_spacing``) follows
the route's length (:func:`pipeline.core.scenario.measurement_count`). The
objective is the posterior variance summed over the test points, each weighted
by the scenario's ``test_weights`` when it has them. :func:`evaluate_path` scores
every method with it; :func:`verify_route` re-derives everything a route file
claims from the scenario alone.
"""
from __future__ import annotations

import numpy as np

from .gp import posterior_trace
from .io import InputFileError
from .geometry import CONTACT_TOL, segments_collide
from .scenario import Scenario, measurement_count, scenario_hash

__all__ = [
    "polyline_length",
    "arc_length_samples",
    "arc_length_samples_batch",
    "evaluate_path",
    "objective",
    "verify_route",
    "load_land",
    "scenario_land",
    "LandFileError",
    "land_crossing",
    "LAND_META_KEY",
    "LENGTH_RTOL",
    "OBJECTIVE_RTOL",
]

#: Relative tolerance on ``length <= budget``.
LENGTH_RTOL = 1e-9
#: Relative tolerance between the reported and the recomputed objective.
OBJECTIVE_RTOL = 1e-6
#: Scenario ``meta`` key naming a GeoJSON file of the true land (the optional
#: coastline check); ``meta["land_geojson_units"]`` is ``"planning"`` (default)
#: or ``"lonlat"`` (projected with the scenario's ``crs`` and ``scale``).
LAND_META_KEY = "land_geojson"

_LAND_CACHE: dict = {}


class LandFileError(InputFileError):
    """A land GeoJSON (``meta.land_geojson``) that is malformed, holds no land polygons or does not
    overlap the scenario's domain in the units it is read in."""


def _land_polygons(d, path) -> list:
    """The Polygon parts of GeoJSON ``d`` (a FeatureCollection, a Feature or a geometry)."""
    from shapely.geometry import shape
    import shapely

    def fail(rule):
        raise LandFileError(f"land file {path} (meta.land_geojson): {rule}")

    if not isinstance(d, dict):
        fail(f"is a JSON {type(d).__name__}; the rule is a GeoJSON FeatureCollection, Feature or geometry")
    feats = d.get("features") if d.get("type") == "FeatureCollection" else [d]
    if not isinstance(feats, list):
        fail("'features' must be a list of GeoJSON features")
    geoms, kinds = [], set()
    for i, f in enumerate(feats):
        g = f.get("geometry") if isinstance(f, dict) and f.get("type") == "Feature" else f
        if not isinstance(g, dict):
            fail(f"feature {i} has no geometry (got {g!r:.40}); every feature needs a Polygon or MultiPolygon")
        try:
            parts = shapely.get_parts(shape(g))
        except (ValueError, TypeError, AttributeError, KeyError, shapely.errors.GEOSException) as exc:
            fail(f"feature {i}: not a GeoJSON geometry ({exc})")
        kinds |= {q.geom_type for q in parts}
        geoms += [q for q in parts if q.geom_type == "Polygon" and not q.is_empty]
    if not geoms:
        got = ", ".join(sorted(kinds)) or "no geometry"
        fail(f"holds no land polygon ({got}); the rule is Polygon or MultiPolygon land areas "
             f"(coastline lines do not bound an area)")
    return geoms


def load_land(path, units: str = "planning", crs: str | None = None, scale: float = 1.0, domain=None):
    """The land polygons of a GeoJSON file as ``(STRtree, [prepared polygons])`` in planning units.

    Cached per (path, modification time, units); ``units="lonlat"`` projects
    the coordinates with ``crs`` and divides by ``scale``. With ``domain`` (a
    :class:`~pipeline.core.scenario.Domain`) the land must come within one domain diagonal of
    it: land that far from every route was read in the wrong units (:class:`LandFileError`).
    """
    import shapely

    from .paths import project_path

    from .io import read_json

    path = project_path(path)
    key = (str(path), path.stat().st_mtime_ns, units, crs, float(scale))
    if key not in _LAND_CACHE:
        geoms = _land_polygons(read_json(path, "land file"), path)   # regular file, size-bounded
        if units == "lonlat":
            if not crs:
                raise ValueError("lon/lat land needs the scenario's crs")
            from pyproj import Transformer

            tf = Transformer.from_crs("EPSG:4326", crs, always_xy=True)

            def _proj(xy):
                x, y = tf.transform(xy[:, 0], xy[:, 1])
                return np.column_stack([x, y]) / float(scale)

            geoms = [shapely.transform(g, _proj) for g in geoms]
        elif units != "planning":
            raise ValueError(f"land_geojson_units must be 'planning' or 'lonlat', got {units!r}")
        for g in geoms:
            shapely.prepare(g)
        _LAND_CACHE.clear()
        _LAND_CACHE[key] = (shapely.STRtree(geoms), geoms)
    out = _LAND_CACHE[key]
    if domain is not None:
        r = float(np.hypot(domain.xmax - domain.xmin, domain.ymax - domain.ymin))
        box = shapely.box(domain.xmin - r, domain.ymin - r, domain.xmax + r, domain.ymax + r)
        if not len(out[0].query(box, predicate="intersects")):
            b = shapely.total_bounds(out[1])
            raise LandFileError(
                f"land file {path} (meta.land_geojson): its polygons, read as land_geojson_units={units!r}, span "
                f"x {b[0]:.4g}..{b[2]:.4g}, y {b[1]:.4g}..{b[3]:.4g}, farther than one domain diagonal from the "
                f"domain x {domain.xmin:g}..{domain.xmax:g}, y {domain.ymin:g}..{domain.ymax:g}; the rule is land "
                f"in the scenario's planning units ('planning') or in lon/lat degrees ('lonlat')")
    return out


def scenario_land(scenario: Scenario):
    """:func:`load_land` of the file ``scenario.meta["land_geojson"]`` in its units, crs, scale and
    domain (the scenario's reading of its land); ``None`` when it names none."""
    land_file = (scenario.meta or {}).get(LAND_META_KEY)
    if not land_file:
        return None
    return load_land(land_file, str(scenario.meta.get("land_geojson_units", "planning")), scenario.crs,
                     scenario.scale, scenario.domain)


def land_crossing(path: np.ndarray, land, tol: float = 1e-6) -> dict:
    """Where the polyline ``path`` (k, 2) runs over land deeper than ``tol``.

    ``land`` is :func:`load_land`'s output. A polyline piece counts when its
    intersection with a land polygon shrunk by ``tol`` is not empty, so
    touching the coastline is allowed. Returns the number of crossing pieces,
    the first one and the length over land (planning units).
    """
    import shapely

    tree, geoms = land
    path = np.asarray(path, float)
    segs = shapely.linestrings(np.stack([path[:-1], path[1:]], axis=1))
    seg_idx, geom_idx = tree.query(segs, predicate="intersects")
    hit = np.zeros(len(segs), bool)
    over = 0.0
    for i, j in zip(seg_idx, geom_idx):
        inter = shapely.intersection(segs[i], geoms[j])
        if inter.length > tol:
            hit[i] = True
            over += float(inter.length)
    return {"n_crossing_segments": int(hit.sum()),
            "first_crossing_segment": int(np.flatnonzero(hit)[0]) if hit.any() else None,
            "length_over_land": over}


def polyline_length(path: np.ndarray) -> float:
    """Total length of a polyline ``path`` (k, 2), in planning units."""
    path = np.asarray(path, dtype=float).reshape(-1, 2)
    return float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))


def arc_length_samples(path: np.ndarray, n: int) -> np.ndarray:
    """``n`` points (n, 2) equally spaced by arc length along ``path`` (k, 2).

    The first is ``path[0]``, the last ``path[-1]``. Zero-length pieces are
    ignored; a path of zero length gives ``n`` copies of its start.
    """
    path = np.asarray(path, dtype=float).reshape(-1, 2)
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    total = cum[-1]
    if total <= 0:
        return np.repeat(path[:1], n, axis=0)
    s = np.linspace(0.0, total, n)
    x = np.interp(s, cum, path[:, 0])
    y = np.interp(s, cum, path[:, 1])
    out = np.stack([x, y], axis=1)
    out[0], out[-1] = path[0], path[-1]
    return out


def arc_length_samples_batch(dense: np.ndarray, n: int) -> np.ndarray:
    """:func:`arc_length_samples` of ``b`` polylines at once: ``dense`` (b, q, 2) -> (b, n, 2)."""
    seg = np.linalg.norm(np.diff(dense, axis=1), axis=2)
    cum = np.concatenate([np.zeros((len(dense), 1)), np.cumsum(seg, axis=1)], axis=1)
    out = np.empty((len(dense), n, 2))
    for i in range(len(dense)):
        s = np.linspace(0.0, cum[i, -1], n)
        out[i, :, 0] = np.interp(s, cum[i], dense[i, :, 0])
        out[i, :, 1] = np.interp(s, cum[i], dense[i, :, 1])
    return out


def evaluate_path(scenario: Scenario, path: np.ndarray) -> tuple[float, np.ndarray]:
    """Score a route: returns ``(J, measurements)``.

    ``measurements`` (n, 2) are arc-length-equispaced along ``path``, ``n`` from
    :func:`~pipeline.core.scenario.measurement_count`; ``J`` is the (weighted)
    posterior-covariance trace at the scenario's test points given them.
    """
    meas = arc_length_samples(path, measurement_count(scenario, polyline_length(path)))
    return objective(scenario, meas), meas


def objective(scenario: Scenario, measurements: np.ndarray) -> float:
    """The planning objective J of ``measurements`` (n, 2): the posterior variance summed over
    the scenario's test points, weighted by ``test_weights`` when it has them."""
    return posterior_trace(scenario.kernel, measurements, scenario.test_points, scenario.test_weights)


def verify_route(scenario: Scenario, route: dict, *, tol: float = CONTACT_TOL, land=None) -> dict:
    """Check a route mapping (the route-file content) against ``scenario``.

    Independent of any planner. Checks: polyline length <= budget (relative
    ``LENGTH_RTOL``), the reported length matches, every polyline point inside
    the domain, no segment between consecutive polyline points penetrating an
    obstacle deeper than ``tol`` (touching allowed), endpoints equal start and
    goal, measurement count and equal arc-length spacing, and J recomputed
    from the measurements equal to the reported objective (``OBJECTIVE_RTOL``).
    A scenario whose ``meta`` has ``ice_check`` also has the route checked against
    its no-go ice raster (:func:`pipeline.core.ice_check.route_ice_check`).

    The route must also carry the hash of the scenario it was planned on
    (``scenario_sha256``, see :func:`pipeline.core.scenario.scenario_hash`):
    a route checked against another scenario, or one without the hash, fails
    the ``scenario`` check.

    When ``land`` (:func:`load_land`) is given, or the scenario's ``meta``
    names a land GeoJSON (:data:`LAND_META_KEY`), the polyline is also checked
    against the true land (check ``land``; a missing file is a violation).

    Returns ``{"ok": bool, "checks": {name: {"ok": bool, ...}}, "violations": [names]}``.
    """
    with np.errstate(all="ignore"):      # absurd numbers fail a check; they do not warn
        return _verify(scenario, route, tol, land)


def _verify(scenario: Scenario, route: dict, tol: float, land=None) -> dict:
    checks: dict[str, dict] = {}
    if not isinstance(route, dict):
        return {"ok": False, "checks": {"format": {"ok": False, "error": "route must be a mapping"}},
                "violations": ["format"]}
    expected_hash = scenario_hash(scenario)
    got = route.get("scenario_sha256")
    checks["scenario"] = {
        "ok": bool(got == expected_hash),
        "reported": got,
        "expected": expected_hash,
        **({} if got == expected_hash else
           {"error": "route carries no scenario hash" if got is None else
            "route was planned on a different scenario"}),
    }
    try:
        path = np.asarray(route["path"], dtype=float)
        meas = np.asarray(route["measurements"], dtype=float)
        if path.ndim != 2 or path.shape[1] != 2 or len(path) < 2 or not np.all(np.isfinite(path)):
            raise ValueError("path must be a list of >= 2 finite [x, y] points")
        if meas.ndim != 2 or meas.shape[1] != 2 or not np.all(np.isfinite(meas)):
            raise ValueError("measurements must be a list of finite [x, y] points")
        reported_obj = float(route["objective"])
        reported_len = float(route["length"])
    except (KeyError, TypeError, ValueError) as exc:
        checks["format"] = {"ok": False, "error": str(exc)}
        return {"ok": False, "checks": checks, "violations": [k for k, v in checks.items() if not v["ok"]]}

    scale = max(1.0, float(np.max(np.abs(path))))
    length = polyline_length(path)
    checks["budget"] = {
        "ok": bool(length <= scenario.budget * (1 + LENGTH_RTOL)),
        "length": length,
        "budget": scenario.budget,
    }
    checks["reported_length"] = {
        "ok": bool(abs(length - reported_len) <= 1e-9 * max(1.0, length)),
        "reported": reported_len,
        "recomputed": length,
    }
    inside = scenario.domain.contains(path, tol)
    checks["domain"] = {"ok": bool(inside.all()), "n_outside": int((~inside).sum())}
    hits = segments_collide(scenario.obstacles, path[:-1], path[1:], tol)
    checks["obstacles"] = {
        "ok": bool(not hits.any()),
        "n_colliding_segments": int(hits.sum()),
        "first_colliding_segment": int(np.flatnonzero(hits)[0]) if hits.any() else None,
    }
    end_tol = 1e-9 * scale
    checks["endpoints"] = {
        "ok": bool(
            np.linalg.norm(path[0] - scenario.start) <= end_tol
            and np.linalg.norm(path[-1] - scenario.goal) <= end_tol
        ),
        "start_error": float(np.linalg.norm(path[0] - scenario.start)),
        "goal_error": float(np.linalg.norm(path[-1] - scenario.goal)),
    }
    n_expected = measurement_count(scenario, length)
    expected = arc_length_samples(path, n_expected)
    count_ok = meas.shape[0] == n_expected
    spacing_err = float(np.max(np.linalg.norm(meas - expected, axis=1))) if count_ok else float("inf")
    checks["measurements"] = {
        "ok": bool(count_ok and spacing_err <= 1e-7 * max(1.0, length)),
        "count": int(meas.shape[0]),
        "expected_count": int(n_expected),
        "max_spacing_error": spacing_err,
    }
    try:
        j = objective(scenario, meas) if len(meas) else float("nan")
    except (np.linalg.LinAlgError, ValueError, FloatingPointError):
        j = float("nan")
    checks["objective"] = {
        "ok": bool(np.isfinite(reported_obj) and np.isfinite(j) and abs(j - reported_obj) <= OBJECTIVE_RTOL * max(abs(j), 1e-12)),
        "reported": reported_obj,
        "recomputed": float(j),
    }
    if scenario.meta.get("ice_check") is not None:      # optional: no-go ice on the raster itself
        from .ice_check import route_ice_check

        checks["ice"] = route_ice_check(scenario.meta["ice_check"], path)
    land_file = (scenario.meta or {}).get(LAND_META_KEY)
    if land is None and land_file:
        try:
            land = scenario_land(scenario)
        except LandFileError as exc:
            checks["land"] = {"ok": False, "error": str(exc)}
        except (OSError, ValueError, KeyError) as exc:
            checks["land"] = {"ok": False, "error": f"land file {land_file}: {exc}"}
    if land is not None:
        checks["land"] = {"ok": True, **land_crossing(path, land, 1e-6 * max(1.0, scale))}
        checks["land"]["ok"] = checks["land"]["n_crossing_segments"] == 0
    violations = [k for k, v in checks.items() if not v["ok"]]
    return {"ok": not violations, "checks": checks, "violations": violations}
