"""Scenario files: the planner's input (YAML), validated into a :class:`Scenario`.

A scenario is one planning problem in planning units (metres for the synthetic
map; projected metres / ``scale`` for the Arctic). :func:`load_scenario`
validates a YAML file and returns a :class:`Scenario`; every error is a
:class:`ScenarioError` whose message names the offending field.

Obstacles are the convex :class:`~pipeline.core.geometry.Circle` and
:class:`~pipeline.core.geometry.Polygon`; the optional roadmap is a
:class:`~pipeline.core.graph.Graph`.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .errors import PipelineError
from .schema import check_keys, load_yaml
from .geometry import CONTACT_TOL, Circle, Domain, Obstacle, Polygon, segments_collide
from .gp import SEKernel
from .graph import Graph

__all__ = [
    "ScenarioError",
    "Circle",
    "Polygon",
    "Obstacle",
    "Domain",
    "Graph",
    "Scenario",
    "load_scenario",
    "save_scenario",
    "scenario_from_dict",
    "scenario_to_dict",
    "scenario_hash",
    "LIMITS",
    "measurement_count",
    "spacing_count",
    "points_in_free_space",
    "inside_domain",
    "segments_collide",
]


class ScenarioError(PipelineError, ValueError):
    """Invalid scenario content; the message names the offending field."""


@dataclass(frozen=True)
class Scenario:
    """One validated planning problem; see the module docstring for units."""

    name: str
    domain: Domain
    obstacles: tuple
    kernel: SEKernel
    test_points: np.ndarray      # (m, 2)
    start: np.ndarray            # (2,)
    goal: np.ndarray             # (2,)
    budget: float
    n_measurements: int
    graph: Graph | None = None
    crs: str | None = None
    scale: float = 1.0
    meta: dict = field(default_factory=dict)
    #: underway sampling: one measurement every ``measurement_spacing`` planning units along
    #: the route (see :func:`measurement_count`); ``n_measurements`` is then the count at the
    #: full budget, recomputed whenever the budget changes (``dataclasses.replace``).
    measurement_spacing: float | None = None
    #: per-test-point weights (m,) of the objective ``sum_j w_j var_post(t_j)``; None: all ones
    #: (the plain posterior trace).
    test_weights: np.ndarray | None = None

    def __post_init__(self):
        if self.measurement_spacing is not None:
            object.__setattr__(self, "n_measurements", spacing_count(self.budget, self.measurement_spacing))


def spacing_count(length: float, spacing: float) -> int:
    """Measurements along a route of ``length`` sampled every ``spacing`` (planning units):
    ``floor(length / spacing) + 1``, at least 2 (the start and the goal)."""
    return max(2, int(math.floor(float(length) / float(spacing) * (1.0 + 1e-12))) + 1)


def measurement_count(scenario: Scenario, length: float) -> int:
    """Number of measurements a route of polyline ``length`` takes in ``scenario``.

    Fixed count (``n_measurements``) unless the scenario samples underway
    (``measurement_spacing``), where the count follows the length
    (:func:`spacing_count`). The measurements are always equally spaced by arc
    length, the first at the start and the last at the goal, so with underway
    sampling their spacing is ``length / floor(length / spacing)``: never
    closer than ``spacing``, the instrument's rate.
    """
    if scenario.measurement_spacing is None:
        return int(scenario.n_measurements)
    return spacing_count(length, scenario.measurement_spacing)


def inside_domain(scenario: Scenario, path: np.ndarray) -> bool:
    """Whether every point of ``path`` (k, 2) lies in the scenario's domain, to the verifier's
    tolerance (:data:`~pipeline.core.geometry.CONTACT_TOL`): the planners' test of their curves and
    routes. A curve whose control points sit on the domain's edge (IPOPT's bounds) has points a
    rounding error (about 1e-16) beyond it, which a strict test rejected (at budget 60 on the
    synthetic map this failed the polish)."""
    return bool(np.all(scenario.domain.contains(path, CONTACT_TOL)))


def points_in_free_space(scenario: Scenario, p: np.ndarray, tol: float = CONTACT_TOL) -> np.ndarray:
    """True (n,) for points inside the domain and not inside any obstacle deeper than ``tol``."""
    p = np.asarray(p, dtype=float).reshape(-1, 2)
    ok = scenario.domain.contains(p, tol)
    for ob in scenario.obstacles:
        ok &= ob.signed_distance(p) >= -tol
    return ok


# --------------------------------------------------------------------------- loading

#: Keys a scenario file may hold, per mapping; anything else is rejected with a suggestion.
TOP_KEYS = ("name", "domain", "obstacles", "graph", "kernel", "test_points", "test_weights", "start", "goal",
            "budget", "n_measurements", "measurement_spacing", "crs", "scale", "meta")
#: ``n_measurements`` or ``measurement_spacing`` (exactly one) is required as well.
REQUIRED_KEYS = ("name", "domain", "kernel", "test_points", "start", "goal", "budget")
DOMAIN_KEYS = ("xmin", "xmax", "ymin", "ymax")
KERNEL_KEYS = ("lengthscale", "variance", "noise_variance")
CIRCLE_KEYS = ("type", "center", "radius")
POLYGON_KEYS = ("type", "vertices")
GRAPH_KEYS = ("vertices", "edges")

#: Explicit bounds where a value could exhaust memory or time (docs/validation.md, "Bounds").
#: The evaluator factorises an n_measurements^2 matrix and multiplies it by the test points;
#: CMA-ES does so for a whole population, direct IPOPT builds it symbolically.
#:
#: Scale: the geometry tolerances are absolute (contact 1e-7, the planners' clearances and
#: snapping distances in planning units), so the planning scale is bounded instead of every
#: tolerance being made relative: coordinates of magnitude <= 1e6 keep 1e-7 above 400
#: floating-point steps; a domain whose larger side lies in [1, 1e6] keeps 1e-7 at most
#: 1e-7 of it; an obstacle at least 1e-4 wide (circle radius, polygon area / perimeter, a
#: lower bound of its inradius) is 1000 contact tolerances deep, so touching can never be
#: mistaken for crossing. Choose ``scale`` (metres per planning unit) so a scenario fits.
LIMITS = {
    "n_measurements": 2000,        # evaluator: 2000^2 doubles = 32 MB, Cholesky ~ 0.1 s
    "test_points": 10000,
    "obstacles": 5000,
    "polygon_vertices": 1000,
    "total_polygon_vertices": 20_000,   # all polygons together (parsing stays within seconds)
    "graph_vertices": 5000,
    "graph_edges": 50000,
    "coordinate": 1e6,             # |x|, |y|, radius (absolute tolerances stay far above rounding)
    "extent": (1.0, 1e6),          # the domain's larger side
    "obstacle_width": 1e-4,        # circle radius, polygon area / perimeter: >= 1000 x CONTACT_TOL
    "budget": 1e12,
    "weight": 1e12,                # test_weights
    "variance": (1e-12, 1e12),     # kernel variance and noise variance
    "lengthscale_rel": (1e-6, 1e6),  # kernel lengthscale relative to the domain's larger side
    "variance_ratio": 1e10,        # variance / noise_variance: conditioning of K + noise I
    "name_length": 200,
}

#: A scenario name becomes part of file names: letters, digits, ``_ - .``, not starting with a dot.
_NAME_RE = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]*")   # used with fullmatch: no trailing newline

_NO = object()


def _fail(fieldname: str, msg: str, value: Any = _NO):
    if value is _NO:
        raise ScenarioError(f"scenario key '{fieldname}': {msg}")
    v = repr(value.tolist() if isinstance(value, np.ndarray) else value)
    if len(v) > 60:
        v = v[:57] + "..."
    raise ScenarioError(f"scenario key '{fieldname}' = {v}: {msg}")


def _keys(d: dict, valid, where: str) -> None:
    msg = check_keys(d, valid, where)
    if msg:
        raise ScenarioError(f"scenario: {msg}")


def _number(d: dict, key: str, fieldname: str, *, positive=False, nonneg=False,
            bound: float = LIMITS["coordinate"]) -> float:
    if key not in d:
        _fail(fieldname, "missing (required)")
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        _fail(fieldname, "must be a finite number", v)
    if isinstance(v, int) and abs(v) > bound:       # before float(): a 400-digit integer overflows
        _fail(fieldname, f"must have magnitude <= {bound:g}", _short_int(v))
    if not math.isfinite(v):
        _fail(fieldname, "must be a finite number", v)
    if positive and v <= 0:
        _fail(fieldname, "must be > 0", v)
    if nonneg and v < 0:
        _fail(fieldname, "must be >= 0", v)
    if abs(v) > bound:
        _fail(fieldname, f"must have magnitude <= {bound:g}", v)
    return float(v)


def _short_int(v: int):
    """A huge integer as a short text for messages (``'<400-digit integer>'``)."""
    return v if abs(v) < 10**15 else f"<{len(str(abs(v)))}-digit integer>"


def _holds_text(v: Any, depth: int = 3) -> bool:
    """Whether the nested lists ``v`` (at most ``depth`` levels) hold a string anywhere: NumPy
    would read ``"7"`` as the number 7, where the file most likely says something else."""
    if isinstance(v, (str, bytes)):
        return True
    if depth and isinstance(v, (list, tuple)):
        return any(_holds_text(q, depth - 1) for q in v)
    return False


def _as_float_array(v: Any, fieldname: str, what: str) -> np.ndarray:
    """``np.asarray(v, float)`` with every failure (wrong shape, text, a 400-digit integer) named."""
    if _holds_text(v):
        _fail(fieldname, f"{what} (it holds text, e.g. a quoted number)", v)
    try:
        return np.asarray(v, dtype=float)
    except OverflowError:
        _fail(fieldname, f"coordinates must have magnitude <= {LIMITS['coordinate']:g} "
                         "(an integer too large for a float)")
    except (TypeError, ValueError):
        _fail(fieldname, what, v)


def _points(v: Any, fieldname: str, *, min_count: int = 1, max_count: int | None = None) -> np.ndarray:
    if not isinstance(v, (list, tuple)) or any(isinstance(q, (str, bytes)) for q in v):
        _fail(fieldname, "must be a list of [x, y] pairs", v)
    if any(isinstance(c, bool) for q in v if isinstance(q, (list, tuple)) for c in q):
        _fail(fieldname, "must hold numbers, not true/false", v)
    if max_count is not None and len(v) > max_count:
        _fail(fieldname, f"has {len(v)} entries; at most {max_count} are allowed")
    a = _as_float_array(v, fieldname, "must be a list of [x, y] pairs of numbers")
    if a.size == 0 and min_count > 0:
        _fail(fieldname, f"needs at least {min_count} point(s), got 0")
    if a.ndim != 2 or a.shape[1] != 2:
        _fail(fieldname, f"must be a list of [x, y] pairs, got shape {a.shape}", v)
    if a.shape[0] < min_count:
        _fail(fieldname, f"needs at least {min_count} point(s), got {a.shape[0]}")
    if not np.all(np.isfinite(a)):
        _fail(fieldname, "contains non-finite values")
    if np.any(np.abs(a) > LIMITS["coordinate"]):
        _fail(fieldname, f"coordinates must have magnitude <= {LIMITS['coordinate']:g}")
    return a


def _point(v: Any, fieldname: str) -> np.ndarray:
    if not isinstance(v, (list, tuple)) or len(v) != 2 or any(isinstance(q, bool) for q in v):
        _fail(fieldname, "must be [x, y] with finite numbers", v)
    a = _as_float_array(v, fieldname, "must be [x, y] with finite numbers")
    if a.shape != (2,) or not np.all(np.isfinite(a)):
        _fail(fieldname, "must be [x, y] with finite numbers", v)
    if np.any(np.abs(a) > LIMITS["coordinate"]):
        _fail(fieldname, f"coordinates must have magnitude <= {LIMITS['coordinate']:g}", v)
    return a


def _polygon(spec: dict, fieldname: str) -> Polygon:
    v = _points(spec.get("vertices"), f"{fieldname}.vertices", min_count=3,
                max_count=LIMITS["polygon_vertices"])
    e = np.roll(v, -1, axis=0) - v
    if np.any(np.linalg.norm(e, axis=1) <= 0):
        _fail(f"{fieldname}.vertices", "has repeated consecutive vertices")
    cross = e[:, 0] * np.roll(e[:, 1], -1) - e[:, 1] * np.roll(e[:, 0], -1)
    scale = np.linalg.norm(e, axis=1) * np.roll(np.linalg.norm(e, axis=1), -1)
    area2 = float(np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1]))
    if area2 < 0:
        _fail(f"{fieldname}.vertices", "must be counter-clockwise (signed area is negative)")
    if area2 == 0 or np.any(cross < -1e-12 * scale):
        _fail(f"{fieldname}.vertices", "polygon is not convex")
    # winding exactly once: total turning 2*pi
    ang = np.arctan2(e[:, 1], e[:, 0])
    turn = np.mod(np.roll(ang, -1) - ang + np.pi, 2 * np.pi) - np.pi
    if abs(turn.sum() - 2 * np.pi) > 1e-6:
        _fail(f"{fieldname}.vertices", "polygon is not convex (self-intersecting)")
    width = 0.5 * area2 / float(np.linalg.norm(e, axis=1).sum())      # area / perimeter <= inradius
    if width < LIMITS["obstacle_width"]:
        _fail(f"{fieldname}.vertices", f"polygon is too thin: area / perimeter {width:.3g} < "
                                       f"{LIMITS['obstacle_width']:g} planning units (see LIMITS; choose 'scale')")
    return Polygon(v)


def _obstacle(spec: Any, i: int) -> Obstacle:
    fieldname = f"obstacles[{i}]"
    if not isinstance(spec, dict):
        _fail(fieldname, "must be a mapping with a 'type'", spec)
    kind = spec.get("type")
    if kind == "circle":
        _keys(spec, CIRCLE_KEYS, fieldname)
        c = _point(spec.get("center"), f"{fieldname}.center")
        r = _number(spec, "radius", f"{fieldname}.radius", positive=True)
        if r < LIMITS["obstacle_width"]:
            _fail(f"{fieldname}.radius", f"must be >= {LIMITS['obstacle_width']:g} planning units "
                                         "(1000 x the contact tolerance; see LIMITS, choose 'scale')", r)
        return Circle(c, r)
    if kind == "polygon":
        _keys(spec, POLYGON_KEYS, fieldname)
        return _polygon(spec, fieldname)
    _fail(f"{fieldname}.type", "must be 'polygon' or 'circle'", kind)


def _kernel(spec: Any) -> SEKernel:
    if not isinstance(spec, dict):
        _fail("kernel", "must be a mapping with lengthscale, variance, noise_variance", spec)
    _keys(spec, KERNEL_KEYS, "kernel")
    lo, hi = LIMITS["variance"]
    var = {}
    for k in ("variance", "noise_variance"):
        var[k] = _number(spec, k, f"kernel.{k}", positive=True, bound=hi)
        if var[k] < lo:
            _fail(f"kernel.{k}", f"must lie in [{lo:g}, {hi:g}] (numerically meaningless outside)", var[k])
    if var["variance"] / var["noise_variance"] > LIMITS["variance_ratio"]:
        _fail("kernel.variance", f"variance / noise_variance must be <= {LIMITS['variance_ratio']:g} "
                                 "(otherwise the GP covariance cannot be factorised reliably)", var["variance"])
    return SEKernel(
        lengthscale=_number(spec, "lengthscale", "kernel.lengthscale", positive=True, bound=hi),
        variance=var["variance"],
        noise_variance=var["noise_variance"],
    )


def _graph(spec: Any, obstacles, domain: Domain) -> Graph:
    if not isinstance(spec, dict):
        _fail("graph", "must be a mapping with vertices and edges", spec)
    _keys(spec, GRAPH_KEYS, "graph")
    v = _points(spec.get("vertices"), "graph.vertices", min_count=2, max_count=LIMITS["graph_vertices"])
    raw = spec.get("edges")
    if not isinstance(raw, (list, tuple)):
        _fail("graph.edges", "must be a list of [i, j] index pairs", raw)
    if len(raw) > LIMITS["graph_edges"]:
        _fail("graph.edges", f"has {len(raw)} entries; at most {LIMITS['graph_edges']} are allowed")
    if any(isinstance(c, bool) for q in raw if isinstance(q, (list, tuple)) for c in q):
        _fail("graph.edges", "must hold integer indices, not true/false", raw)
    e = _as_float_array(raw, "graph.edges", "must be a list of [i, j] index pairs")
    if e.ndim != 2 or e.shape[1] != 2 or e.shape[0] < 1:
        _fail("graph.edges", f"must be a non-empty list of [i, j] index pairs, got shape {e.shape}")
    if not np.all(np.isfinite(e)) or np.any(e != np.round(e)) or np.any(e < 0) or np.any(e >= len(v)):
        _fail("graph.edges", f"indices must be integers in [0, {len(v) - 1}]")
    e = e.astype(int)
    if np.any(e[:, 0] == e[:, 1]):
        _fail("graph.edges", "self-loops are not allowed")
    if not np.all(domain.contains(v)):
        bad = int(np.flatnonzero(~domain.contains(v))[0])
        _fail("graph.vertices", f"vertex {bad} lies outside the domain", v[bad])
    hit = segments_collide(obstacles, v[e[:, 0]], v[e[:, 1]])
    if hit.any():
        k = int(np.flatnonzero(hit)[0])
        _fail("graph.edges", f"edge {k} {e[k].tolist()} crosses an obstacle")
    return Graph(v, e)


def _free_point(p: np.ndarray, fieldname: str, domain: Domain, obstacles) -> None:
    if not domain.contains(p)[0]:
        _fail(fieldname, "lies outside the domain", p)
    for i, ob in enumerate(obstacles):
        if ob.signed_distance(p)[0] < -CONTACT_TOL:
            _fail(fieldname, f"lies inside obstacles[{i}]", p)


def _integer(v: Any, fieldname: str, lo: int, hi: int) -> int:
    """An integer in [lo, hi]; integral floats (``1e3`` in YAML) are accepted."""
    if isinstance(v, float) and math.isfinite(v) and v == int(v):
        v = int(v)
    if isinstance(v, bool) or not isinstance(v, int):
        _fail(fieldname, "must be an integer", v)
    if not lo <= v <= hi:
        _fail(fieldname, f"must lie in [{lo}, {hi}]", v)
    return v


def _check_extent(domain: Domain) -> None:
    """The domain's larger side within ``LIMITS["extent"]`` (the scale bound of the module docs)."""
    lo, hi = LIMITS["extent"]
    extent = max(domain.xmax - domain.xmin, domain.ymax - domain.ymin)
    if not lo <= extent <= hi:
        _fail("domain", f"the larger side is {extent:.6g} planning units; it must lie in [{lo:g}, {hi:g}] "
                        "(the geometry tolerances are absolute; choose 'scale', metres per unit, so it does)",
              domain.as_dict())


def _check_crs_extent(crs: str, domain: Domain, scale: float) -> None:
    """The domain x ``scale`` must be valid coordinates of ``crs``.

    Geographic CRS: longitudes in [-540, 540] and latitudes in [-90, 90] degrees.
    Projected CRS: the domain boundary maps to finite lon/lat and back within 1 mm
    (a domain far outside the projection's Earth, e.g. ``scale: 1e12``, does not).
    """
    from pyproj import CRS, Transformer

    c = CRS.from_user_input(crs)
    t = np.linspace(0.0, 1.0, 9)
    x = np.concatenate([domain.xmin + t * (domain.xmax - domain.xmin), np.full(9, domain.xmax),
                        domain.xmin + t * (domain.xmax - domain.xmin), np.full(9, domain.xmin)]) * scale
    y = np.concatenate([np.full(9, domain.ymin), domain.ymin + t * (domain.ymax - domain.ymin),
                        np.full(9, domain.ymax), domain.ymin + t * (domain.ymax - domain.ymin)]) * scale
    rule = None
    if c.is_geographic:
        if np.abs(x).max() > 540 or np.abs(y).max() > 90:
            rule = ("is geographic (degrees): domain x scale must lie within longitude [-540, 540] and "
                    f"latitude [-90, 90]; got x in [{x.min():.6g}, {x.max():.6g}], y in [{y.min():.6g}, {y.max():.6g}]")
    else:
        tf = Transformer.from_crs(c, "EPSG:4326", always_xy=True)
        with np.errstate(all="ignore"):
            lon, lat = tf.transform(x, y)
            bx, by = tf.transform(lon, lat, direction="INVERSE")
            err = np.hypot(np.asarray(bx) - x, np.asarray(by) - y)
        if not (np.all(np.isfinite(lat)) and np.all(np.abs(lat) <= 90) and np.all(np.isfinite(err))
                and err.max() <= 1e-3):
            rule = ("domain x scale lies outside the projection's valid coordinates (the boundary does not "
                    "map to lon/lat and back within 1 mm); check 'scale' (metres per planning unit)")
    if rule is not None:
        _fail("scale", f"with crs {crs!r}: {rule}", scale)


#: Types of the ``meta`` keys the pipeline reads (other keys are free-form).
META_STR_KEYS = ("land_geojson", "truth_field", "importance_field", "obstacles_geojson")


def _check_meta(meta: Any, crs) -> None:
    """``meta`` is a mapping; the keys the pipeline reads have the right types (``ice_check`` too)."""
    from .paths import project_path

    if not isinstance(meta, dict):
        _fail("meta", "must be a mapping", meta)
    for k in META_STR_KEYS:
        if k in meta:
            v = meta[k]
            if not isinstance(v, str) or not v.strip():
                _fail(f"meta.{k}", "must be a file path (a non-empty string)", v)
            if "\0" in v:
                _fail(f"meta.{k}", "must not contain a NUL character", v)
    land = meta.get("land_geojson")
    if land is not None:
        import os
        import stat

        try:
            mode = os.stat(project_path(land)).st_mode
        except OSError:
            mode = None             # missing: the verifier's land check fails, as documented
        if mode is not None and not stat.S_ISREG(mode):
            _fail("meta.land_geojson", "must name a regular file (it is a directory, FIFO or device)", land)
    units = meta.get("land_geojson_units", "planning")
    if units not in ("planning", "lonlat"):
        _fail("meta.land_geojson_units", "must be 'planning' or 'lonlat'", units)
    if units == "lonlat" and crs is None:
        _fail("meta.land_geojson_units", "'lonlat' needs the scenario's crs", units)
    if "gp_prior_mean" in meta:
        v = meta["gp_prior_mean"]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
            _fail("meta.gp_prior_mean", "must be a finite number", v)
    if meta.get("ice_check") is not None:
        _check_ice_check(meta["ice_check"])


ICE_CHECK_KEYS = ("raster", "variable", "water", "unknown", "limit", "unknown_is_nogo")


def _check_ice_check(spec: Any) -> None:
    if not isinstance(spec, dict):
        _fail("meta.ice_check", "must be a mapping with 'raster' and 'limit'", spec)
    _keys(spec, ICE_CHECK_KEYS, "meta.ice_check")
    for k in ("raster", "limit"):
        if k not in spec:
            _fail(f"meta.ice_check.{k}", "missing (required)")
    if not isinstance(spec["raster"], str) or not spec["raster"].strip():
        _fail("meta.ice_check.raster", "must be a file path (a non-empty string)", spec["raster"])
    lim = spec["limit"]
    if isinstance(lim, bool) or not isinstance(lim, (int, float)) or not 0 <= float(lim) <= 1:
        _fail("meta.ice_check.limit", "must be a concentration in [0, 1]", lim)
    for k in ("variable", "water", "unknown"):
        if spec.get(k) is not None and not isinstance(spec[k], str):
            _fail(f"meta.ice_check.{k}", "must be a variable name (a string)", spec[k])
    if "unknown_is_nogo" in spec and not isinstance(spec["unknown_is_nogo"], bool):
        _fail("meta.ice_check.unknown_is_nogo", "must be true or false", spec["unknown_is_nogo"])


def _crs(v: Any):
    if v is None:
        return None
    if not isinstance(v, str) or not v.strip():
        _fail("crs", "must be a proj/EPSG string or null", v)
    try:
        from pyproj import CRS
        from pyproj.exceptions import CRSError
    except ImportError:      # pragma: no cover - pyproj is a dependency
        return v
    try:
        CRS.from_user_input(v)
    except CRSError as exc:
        _fail("crs", f"is not a valid CRS ({' '.join(str(exc).split())[:120]})", v)
    return v


def scenario_from_dict(d: Any) -> Scenario:
    """Validate a parsed scenario mapping and build a :class:`Scenario`.

    Unknown keys (at any level except ``meta``) are rejected with the nearest
    valid key suggested; required keys must be present; sizes are bounded by
    :data:`LIMITS`.
    """
    if not isinstance(d, dict):
        raise ScenarioError(f"scenario must be a YAML mapping, got {type(d).__name__}")
    _keys(d, TOP_KEYS, "")
    for k in REQUIRED_KEYS:
        if k not in d:
            _fail(k, "missing (required)")
    name = d.get("name")
    if not isinstance(name, str) or not name:
        _fail("name", "must be a non-empty string", name)
    if len(name) > LIMITS["name_length"] or not _NAME_RE.fullmatch(name):
        _fail("name", "must be letters, digits, '_', '-' or '.', not starting with '.' "
                      f"(it becomes part of file names), at most {LIMITS['name_length']} characters", name)
    dom = d.get("domain")
    if not isinstance(dom, dict):
        _fail("domain", "must be a mapping with xmin, xmax, ymin, ymax", dom)
    _keys(dom, DOMAIN_KEYS, "domain")
    domain = Domain(*(_number(dom, k, f"domain.{k}") for k in DOMAIN_KEYS))
    if domain.xmin >= domain.xmax or domain.ymin >= domain.ymax:
        _fail("domain", "needs xmin < xmax and ymin < ymax", dom)
    _check_extent(domain)
    obs_spec = d.get("obstacles")
    obs_spec = [] if obs_spec is None else obs_spec
    if not isinstance(obs_spec, list):
        _fail("obstacles", "must be a list", obs_spec)
    if len(obs_spec) > LIMITS["obstacles"]:
        _fail("obstacles", f"has {len(obs_spec)} entries; at most {LIMITS['obstacles']} are allowed")
    n_vert = sum(len(o.get("vertices") or ()) for o in obs_spec
                 if isinstance(o, dict) and isinstance(o.get("vertices"), (list, tuple)))
    if n_vert > LIMITS["total_polygon_vertices"]:
        _fail("obstacles", f"polygons have {n_vert} vertices in all; at most "
                           f"{LIMITS['total_polygon_vertices']} are allowed")
    obstacles = tuple(_obstacle(s, i) for i, s in enumerate(obs_spec))
    kernel = _kernel(d.get("kernel"))
    extent = max(domain.xmax - domain.xmin, domain.ymax - domain.ymin)
    lo, hi = LIMITS["lengthscale_rel"]
    if not lo * extent <= kernel.lengthscale <= hi * extent:
        _fail("kernel.lengthscale", f"must lie in [{lo:g}, {hi:g}] x the domain extent {extent:g} "
                                    "(outside, the kernel under- or overflows)", kernel.lengthscale)
    test_points = _points(d.get("test_points"), "test_points", max_count=LIMITS["test_points"])
    if not np.all(domain.contains(test_points)):
        bad = int(np.flatnonzero(~domain.contains(test_points))[0])
        _fail("test_points", f"all test points must lie inside the domain (test point {bad} does not)",
              test_points[bad])
    start = _point(d.get("start"), "start")
    goal = _point(d.get("goal"), "goal")
    _free_point(start, "start", domain, obstacles)
    _free_point(goal, "goal", domain, obstacles)
    budget = _number(d, "budget", "budget", positive=True, bound=LIMITS["budget"])
    if budget < float(np.linalg.norm(goal - start)):
        _fail("budget", f"is shorter than the straight-line distance "
                        f"{float(np.linalg.norm(goal - start)):.6g} from start to goal", budget)
    nm, spacing = _sampling(d, budget)
    weights = _test_weights(d.get("test_weights"), len(test_points))
    graph = _graph(d["graph"], obstacles, domain) if d.get("graph") is not None else None
    crs = _crs(d.get("crs"))
    scale = (_number(d, "scale", "scale", positive=True, bound=LIMITS["budget"])
             if d.get("scale") is not None else 1.0)
    if crs is not None:
        _check_crs_extent(crs, domain, scale)
    meta = d.get("meta", {}) or {}
    _check_meta(meta, crs)
    return Scenario(
        name=name, domain=domain, obstacles=obstacles, kernel=kernel, test_points=test_points,
        start=start, goal=goal, budget=budget, n_measurements=nm, graph=graph, crs=crs,
        scale=scale, meta=meta, measurement_spacing=spacing, test_weights=weights,
    )


def _sampling(d: dict, budget: float) -> tuple[int, float | None]:
    """``(n_measurements, measurement_spacing)`` from the file: a fixed count or underway
    sampling, exactly one of the two."""
    has_n, has_s = d.get("n_measurements") is not None, d.get("measurement_spacing") is not None
    if has_n == has_s:
        _fail("n_measurements", "give exactly one of n_measurements (a fixed count) and "
                                "measurement_spacing (one measurement every spacing along the route)")
    if has_n:
        return _integer(d.get("n_measurements"), "n_measurements", 2, LIMITS["n_measurements"]), None
    spacing = _number(d, "measurement_spacing", "measurement_spacing", positive=True)
    n = spacing_count(budget, spacing)
    if n > LIMITS["n_measurements"]:
        _fail("measurement_spacing", f"gives {n} measurements along the budget {budget:g}; at most "
                                     f"{LIMITS['n_measurements']} are allowed", spacing)
    return n, spacing


def _test_weights(v: Any, m: int) -> np.ndarray | None:
    """Positive finite weights (m,) of the test points, or None."""
    if v is None:
        return None
    if not isinstance(v, (list, tuple)) or any(isinstance(q, (bool, str, bytes)) for q in v):
        _fail("test_weights", "must be a list of positive numbers, one per test point", v)
    try:
        w = np.asarray(v, dtype=float)
    except (TypeError, ValueError, OverflowError):
        _fail("test_weights", "must be a list of positive numbers, one per test point", v)
    if w.ndim != 1 or len(w) != m:
        _fail("test_weights", f"needs one weight per test point ({m}), got shape {w.shape}")
    if not np.all(np.isfinite(w)) or np.any(w <= 0) or np.any(w > LIMITS["weight"]):
        _fail("test_weights", f"weights must be finite, > 0 and <= {LIMITS['weight']:g}")
    return w


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario YAML file; every :class:`ScenarioError` names the file."""
    path = Path(path)
    try:
        d = load_yaml(path, "scenario file")        # regular file, size-bounded (core.io)
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None
    try:
        scenario = scenario_from_dict(d)
    except ScenarioError as exc:
        msg = str(exc)
        msg = msg[len("scenario: "):] if msg.startswith("scenario: ") else msg
        raise ScenarioError(f"scenario file {path}: {msg}") from None
    _check_land_file(scenario, path)
    return scenario


def _check_land_file(scenario: Scenario, path: Path) -> None:
    """The land file a scenario names, read once here (the verifier reuses it): malformed, without
    polygons or far from the domain in its units is a :class:`ScenarioError`; a missing file is left
    to the verifier's land check, which then rejects every route (docs/validation.md)."""
    from .evaluation import LAND_META_KEY, LandFileError, scenario_land
    from .paths import project_path

    land = (scenario.meta or {}).get(LAND_META_KEY)
    if not land or not project_path(land).is_file():
        return
    try:
        scenario_land(scenario)
    except LandFileError as exc:
        raise ScenarioError(f"scenario file {path}: {exc}") from None


def scenario_hash(s: Scenario) -> str:
    """sha256 (hex) of the canonical scenario mapping (:func:`scenario_to_dict`, sorted keys).

    Route files carry it (``scenario_sha256``); ``verify`` and ``export`` compare
    it with the scenario they are given, so a route is never checked against,
    or exported with, another scenario.
    """
    import hashlib
    import json

    text = json.dumps(scenario_to_dict(s), sort_keys=True, separators=(",", ":"), allow_nan=False, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def scenario_to_dict(s: Scenario) -> dict:
    """Inverse of :func:`scenario_from_dict` (plain Python types only)."""
    d = {
        "name": s.name,
        "domain": s.domain.as_dict(),
        "obstacles": [o.as_dict() for o in s.obstacles],
        "kernel": s.kernel.as_dict(),
        "test_points": [[float(x), float(y)] for x, y in s.test_points],
        "start": [float(v) for v in s.start],
        "goal": [float(v) for v in s.goal],
        "budget": float(s.budget),
        "n_measurements": int(s.n_measurements),
        "crs": s.crs,
        "scale": float(s.scale),
    }
    if s.measurement_spacing is not None:       # the count follows the length: not stored
        del d["n_measurements"]
        d["measurement_spacing"] = float(s.measurement_spacing)
    if s.test_weights is not None:
        d["test_weights"] = [float(w) for w in s.test_weights]
    if s.graph is not None:
        d["graph"] = s.graph.as_dict()
    if s.meta:
        d["meta"] = s.meta
    return d


def save_scenario(s: Scenario, path: str | Path) -> None:
    """Write ``s`` as YAML atomically (temporary file, then rename)."""
    from .io import atomic_write_text

    class _NoAliases(yaml.SafeDumper):          # the loader rejects aliases; never write any
        def ignore_aliases(self, data):
            return True

    atomic_write_text(path, yaml.dump(scenario_to_dict(s), Dumper=_NoAliases, sort_keys=False))
