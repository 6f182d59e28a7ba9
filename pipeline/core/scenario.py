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
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .errors import PipelineError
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
    "points_in_free_space",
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


def points_in_free_space(scenario: Scenario, p: np.ndarray, tol: float = CONTACT_TOL) -> np.ndarray:
    """True (n,) for points inside the domain and not inside any obstacle deeper than ``tol``."""
    p = np.asarray(p, dtype=float).reshape(-1, 2)
    ok = scenario.domain.contains(p, tol)
    for ob in scenario.obstacles:
        ok &= ob.signed_distance(p) >= -tol
    return ok


# --------------------------------------------------------------------------- loading

def _fail(fieldname: str, msg: str):
    raise ScenarioError(f"scenario field '{fieldname}': {msg}")


def _number(d: dict, key: str, fieldname: str, *, positive=False, nonneg=False) -> float:
    if key not in d:
        _fail(fieldname, "missing")
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        _fail(fieldname, f"must be a finite number, got {v!r}")
    if positive and v <= 0:
        _fail(fieldname, f"must be > 0, got {v}")
    if nonneg and v < 0:
        _fail(fieldname, f"must be >= 0, got {v}")
    return float(v)


def _points(v: Any, fieldname: str, *, min_count: int = 1) -> np.ndarray:
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        _fail(fieldname, "must be a list of [x, y] pairs")
    if a.ndim != 2 or a.shape[1] != 2:
        _fail(fieldname, f"must be a list of [x, y] pairs, got shape {a.shape}")
    if a.shape[0] < min_count:
        _fail(fieldname, f"needs at least {min_count} point(s), got {a.shape[0]}")
    if not np.all(np.isfinite(a)):
        _fail(fieldname, "contains non-finite values")
    return a


def _point(v: Any, fieldname: str) -> np.ndarray:
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        _fail(fieldname, "must be [x, y]")
    if a.shape != (2,) or not np.all(np.isfinite(a)):
        _fail(fieldname, f"must be [x, y] with finite numbers, got {v!r}")
    return a


def _polygon(spec: dict, fieldname: str) -> Polygon:
    v = _points(spec.get("vertices"), f"{fieldname}.vertices", min_count=3)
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
    return Polygon(v)


def _obstacle(spec: Any, i: int) -> Obstacle:
    fieldname = f"obstacles[{i}]"
    if not isinstance(spec, dict):
        _fail(fieldname, "must be a mapping with a 'type'")
    kind = spec.get("type")
    if kind == "circle":
        c = _point(spec.get("center"), f"{fieldname}.center")
        r = _number(spec, "radius", f"{fieldname}.radius", positive=True)
        return Circle(c, r)
    if kind == "polygon":
        return _polygon(spec, fieldname)
    _fail(f"{fieldname}.type", f"must be 'polygon' or 'circle', got {kind!r}")


def _kernel(spec: Any) -> SEKernel:
    if not isinstance(spec, dict):
        _fail("kernel", "must be a mapping with lengthscale, variance, noise_variance")
    return SEKernel(
        lengthscale=_number(spec, "lengthscale", "kernel.lengthscale", positive=True),
        variance=_number(spec, "variance", "kernel.variance", positive=True),
        noise_variance=_number(spec, "noise_variance", "kernel.noise_variance", positive=True),
    )


def _graph(spec: Any, obstacles, domain: Domain) -> Graph:
    if not isinstance(spec, dict):
        _fail("graph", "must be a mapping with vertices and edges")
    v = _points(spec.get("vertices"), "graph.vertices", min_count=2)
    try:
        e = np.asarray(spec.get("edges"), dtype=float)
    except (TypeError, ValueError):
        _fail("graph.edges", "must be a list of [i, j] index pairs")
    if e.ndim != 2 or e.shape[1] != 2 or e.shape[0] < 1:
        _fail("graph.edges", f"must be a non-empty list of [i, j] index pairs, got shape {e.shape}")
    if np.any(e != np.round(e)) or np.any(e < 0) or np.any(e >= len(v)):
        _fail("graph.edges", f"indices must be integers in [0, {len(v) - 1}]")
    e = e.astype(int)
    if np.any(e[:, 0] == e[:, 1]):
        _fail("graph.edges", "self-loops are not allowed")
    if not np.all(domain.contains(v)):
        bad = int(np.flatnonzero(~domain.contains(v))[0])
        _fail("graph.vertices", f"vertex {bad} lies outside the domain")
    hit = segments_collide(obstacles, v[e[:, 0]], v[e[:, 1]])
    if hit.any():
        k = int(np.flatnonzero(hit)[0])
        _fail("graph.edges", f"edge {k} {e[k].tolist()} crosses an obstacle")
    return Graph(v, e)


def _free_point(p: np.ndarray, fieldname: str, domain: Domain, obstacles) -> None:
    if not domain.contains(p)[0]:
        _fail(fieldname, f"{p.tolist()} lies outside the domain")
    for i, ob in enumerate(obstacles):
        if ob.signed_distance(p)[0] < -CONTACT_TOL:
            _fail(fieldname, f"{p.tolist()} lies inside obstacles[{i}]")


def scenario_from_dict(d: Any) -> Scenario:
    """Validate a parsed scenario mapping and build a :class:`Scenario`."""
    if not isinstance(d, dict):
        raise ScenarioError("scenario must be a YAML mapping")
    name = d.get("name")
    if not isinstance(name, str) or not name:
        _fail("name", "must be a non-empty string")
    dom = d.get("domain")
    if not isinstance(dom, dict):
        _fail("domain", "must be a mapping with xmin, xmax, ymin, ymax")
    domain = Domain(*(_number(dom, k, f"domain.{k}") for k in ("xmin", "xmax", "ymin", "ymax")))
    if domain.xmin >= domain.xmax or domain.ymin >= domain.ymax:
        _fail("domain", "needs xmin < xmax and ymin < ymax")
    obs_spec = d.get("obstacles", []) or []
    if not isinstance(obs_spec, list):
        _fail("obstacles", "must be a list")
    obstacles = tuple(_obstacle(s, i) for i, s in enumerate(obs_spec))
    kernel = _kernel(d.get("kernel"))
    test_points = _points(d.get("test_points"), "test_points")
    if not np.all(domain.contains(test_points)):
        _fail("test_points", "all test points must lie inside the domain")
    start = _point(d.get("start"), "start")
    goal = _point(d.get("goal"), "goal")
    _free_point(start, "start", domain, obstacles)
    _free_point(goal, "goal", domain, obstacles)
    budget = _number(d, "budget", "budget", positive=True)
    if budget < float(np.linalg.norm(goal - start)):
        _fail("budget", f"{budget} is shorter than the straight-line distance "
                        f"{float(np.linalg.norm(goal - start)):.6g} from start to goal")
    nm = d.get("n_measurements")
    if isinstance(nm, bool) or not isinstance(nm, int) or nm < 2:
        _fail("n_measurements", f"must be an integer >= 2, got {nm!r}")
    graph = _graph(d["graph"], obstacles, domain) if d.get("graph") is not None else None
    crs = d.get("crs")
    if crs is not None and not isinstance(crs, str):
        _fail("crs", "must be a proj string or null")
    scale = _number(d, "scale", "scale", positive=True) if "scale" in d else 1.0
    meta = d.get("meta", {}) or {}
    if not isinstance(meta, dict):
        _fail("meta", "must be a mapping")
    return Scenario(
        name=name, domain=domain, obstacles=obstacles, kernel=kernel, test_points=test_points,
        start=start, goal=goal, budget=budget, n_measurements=nm, graph=graph, crs=crs,
        scale=scale, meta=meta,
    )


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario YAML file."""
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"scenario file not found: {path}")
    try:
        d = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ScenarioError(f"scenario file {path} is not valid YAML: {exc}") from None
    return scenario_from_dict(d)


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
    if s.graph is not None:
        d["graph"] = s.graph.as_dict()
    if s.meta:
        d["meta"] = s.meta
    return d


def save_scenario(s: Scenario, path: str | Path) -> None:
    """Write ``s`` as YAML atomically (temporary file, then rename)."""
    from .io import atomic_write_text

    atomic_write_text(path, yaml.safe_dump(scenario_to_dict(s), sort_keys=False))
