"""Memory guard of the spline NLP: estimate a build's memory and fail fast when it would not fit.

A built CasADi/IPOPT spline NLP (:class:`pipeline.planning.spline_nlp.SplineNLP`)
grows with obstacle faces x obstacle samples x control points; one solve over
all of a large map's pieces (the direct baseline on the Arctic map) can need
more memory than the machine has. :func:`check_nlp_memory` refuses such a
build with a :class:`MemoryError` that says what to lower, before CasADi
starts.
"""
from __future__ import annotations

from .spline_nlp import SplineShape

__all__ = ["BYTES_PER_FACE_SAMPLE", "estimate_nlp_bytes", "available_memory_bytes", "check_nlp_memory"]

#: Bytes per (obstacle face x obstacle sample) of a built ``mx`` spline NLP with 14
#: control points (measured: 41-46 KB on the Arctic pieces, 10 and 40 of them,
#: n_obs = 200); proportional to the control-point count.
BYTES_PER_FACE_SAMPLE = 46e3


def _faces(shape: SplineShape) -> int:
    """Obstacle faces of ``shape``'s slots (a circle counts as one)."""
    return int(shape.n_circles) + sum(int(f) * int(c) for f, c in shape.polygons)


def estimate_nlp_bytes(shape: SplineShape) -> float:
    """Rough memory (bytes) of building the NLP of ``shape``: faces x samples x control points,
    plus the objective's ``n_samples^2 x n_control`` part. The ``composed`` backend calls one
    cached function per obstacle row instead of expanding the faces into the graph, so only
    the objective part counts there (the Arctic plan stage, direct IPOPT over all 341 pieces
    with it, peaks at about 0.5 GiB)."""
    objective = 8.0 * (int(shape.n_samples) ** 2) * int(shape.n_control) * 64
    if shape.backend == "composed":
        return objective
    return BYTES_PER_FACE_SAMPLE * max(_faces(shape), 1) * int(shape.n_obs) * int(shape.n_control) / 14.0 \
        + objective


def available_memory_bytes() -> float:
    """``MemAvailable`` from /proc/meminfo (inf where unknown)."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024.0
    except OSError:
        pass
    return float("inf")


def check_nlp_memory(shape: SplineShape, what: str, limit_bytes: float | None = None) -> float:
    """Fail fast (:class:`MemoryError` with a clear message) when the NLP would not fit.

    ``limit_bytes`` defaults to the available memory (``MemAvailable``; the estimate is
    itself ~15% above the measured peak). Returns the estimate.
    """
    est = estimate_nlp_bytes(shape)
    limit = available_memory_bytes() if limit_bytes is None else float(limit_bytes)
    if est > limit:
        raise MemoryError(
            f"{what}: the NLP would need about {est / 2**30:.1f} GiB ({_faces(shape)} obstacle faces x "
            f"{shape.n_obs} obstacle samples x {shape.n_control} control points), more than the "
            f"{limit / 2**30:.1f} GiB allowed; lower n_obs or the obstacle count")
    return est
