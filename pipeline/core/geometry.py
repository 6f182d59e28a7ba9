"""Convex obstacles and the exact geometric tests every part shares (pure).

:class:`Circle` and :class:`Polygon` (counter-clockwise vertices) offer
vectorised ``signed_distance`` for points (n, 2) and ``segments_penetrate``
for straight segments; :func:`segments_collide` tests many segments against
many obstacles. Touching a boundary (penetration below :data:`CONTACT_TOL`)
is allowed. :class:`Domain` is the axis-aligned planning rectangle. All
lengths are planning units.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Union

import numpy as np

__all__ = ["CONTACT_TOL", "Circle", "Polygon", "Obstacle", "Domain", "segments_collide"]

#: Penetration depth (planning units) below which contact counts as touching. An
#: absolute tolerance: the scenario schema bounds the planning scale (coordinates,
#: domain size and obstacle width, :data:`pipeline.core.scenario.LIMITS`) so that it
#: is always far above floating-point resolution and far below any obstacle's width.
CONTACT_TOL = 1e-7

#: At most this many (segment, face) pairs are held in memory at once by the polygon test.
_CHUNK_ELEMENTS = 1 << 20


@dataclass(frozen=True)
class Circle:
    """Disc obstacle with ``center`` (2,) and ``radius`` in planning units."""

    center: np.ndarray
    radius: float

    def signed_distance(self, p: np.ndarray) -> np.ndarray:
        """Signed distance of points ``p`` (n, 2) to the boundary; negative inside."""
        p = np.asarray(p, dtype=float).reshape(-1, 2)
        return np.hypot(p[:, 0] - self.center[0], p[:, 1] - self.center[1]) - self.radius

    def segments_penetrate(self, a: np.ndarray, b: np.ndarray, tol: float = CONTACT_TOL) -> np.ndarray:
        """For segments ``a[i] -> b[i]`` (n, 2) each, True where one enters the disc deeper than ``tol``."""
        a = np.asarray(a, dtype=float).reshape(-1, 2)
        b = np.asarray(b, dtype=float).reshape(-1, 2)
        d = b - a
        dd = np.einsum("ij,ij->i", d, d)
        t = np.where(dd > 0, np.einsum("ij,ij->i", self.center - a, d) / np.where(dd > 0, dd, 1.0), 0.0)
        t = np.clip(t, 0.0, 1.0)
        closest = a + t[:, None] * d
        return np.hypot(*(closest - self.center).T) < self.radius - tol

    def width(self) -> float:
        """Smallest extent over all directions (planning units): the diameter."""
        return 2.0 * float(self.radius)

    def bounds(self) -> tuple[float, float, float, float]:
        c, r = self.center, self.radius
        return (c[0] - r, c[1] - r, c[0] + r, c[1] + r)

    def bounds_in_frame(self, origin: np.ndarray, axes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(lo, hi)`` (2,) each: the bounding box in the orthonormal frame at ``origin`` (2,)
        whose rows of ``axes`` (2, 2) are the unit axes (exact for a disc)."""
        c = np.asarray(axes, float) @ (np.asarray(self.center, float) - np.asarray(origin, float))
        return c - self.radius, c + self.radius

    def to_shapely(self, resolution: int = 64):
        import shapely

        return shapely.Point(self.center).buffer(self.radius, quad_segs=resolution)

    def as_dict(self) -> dict:
        return {"type": "circle", "center": [float(v) for v in self.center], "radius": float(self.radius)}


@dataclass(frozen=True)
class Polygon:
    """Convex polygon obstacle with counter-clockwise ``vertices`` (k, 2)."""

    vertices: np.ndarray
    normals: np.ndarray = field(init=False, repr=False)   # (k, 2) outward unit normals
    offsets: np.ndarray = field(init=False, repr=False)   # (k,) n_i . x <= o_i inside

    def __post_init__(self):
        v = np.asarray(self.vertices, dtype=float)
        e = np.roll(v, -1, axis=0) - v
        n = np.stack([e[:, 1], -e[:, 0]], axis=1)
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        object.__setattr__(self, "vertices", v)
        object.__setattr__(self, "normals", n)
        object.__setattr__(self, "offsets", np.einsum("ij,ij->i", n, v))

    def face_distances(self, p: np.ndarray) -> np.ndarray:
        """Outward distances (n, k) of points ``p`` (n, 2) to each face's line."""
        p = np.asarray(p, dtype=float).reshape(-1, 2)
        return p @ self.normals.T - self.offsets

    def signed_distance(self, p: np.ndarray) -> np.ndarray:
        """Signed distance of ``p`` (n, 2) to the boundary (exact; negative inside)."""
        import shapely

        p = np.asarray(p, dtype=float).reshape(-1, 2)
        inside_depth = self.face_distances(p).max(axis=1)
        poly = shapely.Polygon(self.vertices)
        outside = shapely.distance(poly.exterior, shapely.points(p))
        return np.where(inside_depth < 0, inside_depth, outside)

    def segments_penetrate(self, a: np.ndarray, b: np.ndarray, tol: float = CONTACT_TOL) -> np.ndarray:
        """True where segment ``a[i] -> b[i]`` (n, 2) enters the polygon deeper than ``tol``.

        Exact for straight segments: the depth ``min_faces(o - n.x)`` exceeds
        ``tol`` at a point iff the point lies strictly inside every face moved
        inward by ``tol``, so the segment is clipped against those k half-planes
        (Cyrus-Beck) and penetrates iff the clipped parameter interval is not
        empty. O(n k) time and memory, in chunks of at most
        ``_CHUNK_ELEMENTS`` (segment, face) pairs.
        """
        a = np.asarray(a, dtype=float).reshape(-1, 2)
        b = np.asarray(b, dtype=float).reshape(-1, 2)
        out = np.zeros(len(a), dtype=bool)
        step = max(1, _CHUNK_ELEMENTS // max(1, len(self.offsets)))
        for i in range(0, len(a), step):
            out[i:i + step] = self._clip_nonempty(a[i:i + step], b[i:i + step], tol)
        return out

    def _clip_nonempty(self, a: np.ndarray, b: np.ndarray, tol: float) -> np.ndarray:
        """(n,) whether ``{t in [0, 1] : f_i(a + t (b - a)) < -tol for every face i}`` is not empty."""
        fa = a @ self.normals.T - self.offsets + tol      # (n, k): f_i(t) + tol at t = 0
        slope = (b - a) @ self.normals.T                   # (n, k): d f_i / dt
        with np.errstate(divide="ignore", invalid="ignore"):
            t = -fa / slope                                # where face i's constraint switches
        lo = np.where(slope < 0, t, -np.inf).max(axis=1)  # entering faces: t > lo
        hi = np.where(slope > 0, t, np.inf).min(axis=1)   # leaving faces: t < hi
        parallel_out = ((slope == 0) & (fa >= 0)).any(axis=1)
        return (np.maximum(lo, 0.0) < np.minimum(hi, 1.0)) & ~parallel_out

    def width(self) -> float:
        """Smallest extent over all directions (planning units): for a convex polygon the
        least, over its faces, of the farthest vertex's distance behind the face's line."""
        return float(np.min(np.max(self.offsets[None, :] - self.vertices @ self.normals.T, axis=0)))

    def bounds(self) -> tuple[float, float, float, float]:
        v = self.vertices
        return (v[:, 0].min(), v[:, 1].min(), v[:, 0].max(), v[:, 1].max())

    def bounds_in_frame(self, origin: np.ndarray, axes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(lo, hi)`` (2,) each: the bounding box in the orthonormal frame at ``origin`` (2,)
        whose rows of ``axes`` (2, 2) are the unit axes (over the vertices: exact, convex)."""
        q = (self.vertices - np.asarray(origin, float)) @ np.asarray(axes, float).T
        return q.min(axis=0), q.max(axis=0)

    def to_shapely(self):
        import shapely

        return shapely.Polygon(self.vertices)

    def as_dict(self) -> dict:
        return {"type": "polygon", "vertices": [[float(x), float(y)] for x, y in self.vertices]}


Obstacle = Union[Circle, Polygon]


@dataclass(frozen=True)
class Domain:
    """Axis-aligned convex workspace ``M`` in planning units."""

    xmin: float
    xmax: float
    ymin: float
    ymax: float

    def contains(self, p: np.ndarray, tol: float = 0.0) -> np.ndarray:
        p = np.asarray(p, dtype=float).reshape(-1, 2)
        return (
            (p[:, 0] >= self.xmin - tol)
            & (p[:, 0] <= self.xmax + tol)
            & (p[:, 1] >= self.ymin - tol)
            & (p[:, 1] <= self.ymax + tol)
        )

    def as_dict(self) -> dict:
        return {k: float(getattr(self, k)) for k in ("xmin", "xmax", "ymin", "ymax")}


def segments_collide(obstacles, a: np.ndarray, b: np.ndarray, tol: float = CONTACT_TOL) -> np.ndarray:
    """True (n,) where segment ``a[i] -> b[i]`` penetrates any obstacle deeper than ``tol``."""
    a = np.asarray(a, dtype=float).reshape(-1, 2)
    b = np.asarray(b, dtype=float).reshape(-1, 2)
    hit = np.zeros(len(a), dtype=bool)
    lo = np.minimum(a, b)
    hi = np.maximum(a, b)
    for ob in obstacles:
        x0, y0, x1, y1 = ob.bounds()
        near = (hi[:, 0] > x0) & (lo[:, 0] < x1) & (hi[:, 1] > y0) & (lo[:, 1] < y1) & ~hit
        if near.any():
            idx = np.flatnonzero(near)
            hit[idx] |= ob.segments_penetrate(a[idx], b[idx], tol)
    return hit
