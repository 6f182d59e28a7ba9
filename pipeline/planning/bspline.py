"""Clamped uniform B-splines in numpy/scipy: knots, basis matrices, evaluation.

A clamped B-spline of degree ``d`` with ``n`` control points ``P`` (n, 2) is
evaluated at fixed parameters ``s`` (q,) in ``[0, 1]`` as ``B(s) @ P`` with a
constant basis matrix ``B`` (q, n) from :meth:`scipy.interpolate.BSpline.design_matrix`.
The curve is linear in ``P``, so every sampled quantity of the spline NLP
(:mod:`pipeline.planning.spline_nlp`) is a constant matrix times the decision
variables.

The knot vector is defined once, by :func:`clamped_uniform_knots`; the basis,
the Greville abscissae and the straight control points all derive from it. The
parameters at which the planners sample a curve are defined here too:
:func:`midpoint_parameters` (objective and obstacle samples, at cell midpoints,
so two adjacent segments never both sample their shared vertex) and
:func:`dense_parameters` (the output polyline, ends included). Control points
and curve points are in planning units.
"""
from __future__ import annotations

import numpy as np
from scipy.interpolate import BSpline

__all__ = [
    "clamped_uniform_knots",
    "basis_matrix",
    "evaluate_spline",
    "greville_abscissae",
    "straight_control_points",
    "midpoint_parameters",
    "dense_parameters",
    "dense_polyline",
    "refit_control_points",
]


def clamped_uniform_knots(n_control: int, degree: int) -> np.ndarray:
    """Clamped uniform knot vector on ``[0, 1]``, shape (n_control + degree + 1,).

    ``degree`` zeros, ``n_control - degree + 1`` uniform knots from 0 to 1, then
    ``degree`` ones: the curve starts at the first control point and ends at the
    last. :class:`ValueError` when ``n_control < degree + 1``.
    """
    if n_control < degree + 1:
        raise ValueError(f"need at least degree + 1 = {degree + 1} control points, got {n_control}")
    inner = np.linspace(0.0, 1.0, n_control - degree + 1)
    return np.concatenate([np.zeros(degree), inner, np.ones(degree)])


def basis_matrix(n_control: int, degree: int, s: np.ndarray) -> np.ndarray:
    """Dense basis matrix (q, n_control) at parameters ``s`` (q,) in ``[0, 1]``.

    ``basis_matrix(...) @ P`` gives the curve points (q, 2); rows sum to one.
    Parameters outside ``[0, 1]`` are clipped to it.
    """
    s = np.clip(np.asarray(s, dtype=float).reshape(-1), 0.0, 1.0)
    t = clamped_uniform_knots(n_control, degree)
    return BSpline.design_matrix(s, t, degree).toarray()


def evaluate_spline(control_points: np.ndarray, degree: int, s: np.ndarray) -> np.ndarray:
    """Curve points (q, 2) of the clamped spline with ``control_points`` (n, 2) at ``s`` (q,)."""
    p = np.asarray(control_points, dtype=float).reshape(-1, 2)
    return basis_matrix(len(p), degree, s) @ p


def greville_abscissae(n_control: int, degree: int) -> np.ndarray:
    """Greville abscissae (n_control,) of the clamped uniform knots, in ``[0, 1]``."""
    t = clamped_uniform_knots(n_control, degree)
    return np.array([t[i + 1:i + degree + 1].mean() for i in range(n_control)])


def straight_control_points(u: np.ndarray, v: np.ndarray, n_control: int, degree: int) -> np.ndarray:
    """Control points (n_control, 2) on the segment ``u -> v`` (2,) at the Greville abscissae.

    By the linear precision of B-splines the curve is then the segment traversed
    at constant speed (parameter ``s`` maps to ``u + s (v - u)``).
    """
    w = greville_abscissae(n_control, degree)[:, None]
    return (1.0 - w) * np.asarray(u, float)[None, :] + w * np.asarray(v, float)[None, :]


def midpoint_parameters(n: int) -> np.ndarray:
    """The ``n`` cell-midpoint parameters ``s_i = (i + 1/2) / n`` (n,) in ``(0, 1)``.

    Where the planners put a curve's objective samples and obstacle samples:
    never at the ends, so adjacent segments do not both sample their shared
    vertex.
    """
    return (np.arange(n) + 0.5) / n


def dense_parameters(n_length: int) -> np.ndarray:
    """The ``n_length + 1`` uniform parameters (n_length + 1,) from 0 to 1 of the output
    polyline (``n_length`` pieces, ends included)."""
    return np.linspace(0.0, 1.0, n_length + 1)


def dense_polyline(control_points: np.ndarray, degree: int, n_length: int) -> np.ndarray:
    """The output polyline (n_length + 1, 2) of a spline with ``control_points`` (n, 2).

    The curve at :func:`dense_parameters`; its first and last points are set to
    the first and last control points exactly (the basis reproduces them only
    to rounding), so consecutive segments join without a gap.
    """
    pts = evaluate_spline(control_points, degree, dense_parameters(n_length))
    pts[0], pts[-1] = control_points[0], control_points[-1]
    return pts


def refit_control_points(control_points: np.ndarray, n_target: int, degree: int,
                         n_fit: int = 200) -> np.ndarray:
    """Control points (n_target, 2) of a spline close to the one of ``control_points`` (n, 2).

    Least squares on ``n_fit`` uniform parameters, with both end points kept
    exactly; ``n_target >= n`` (more control points only add freedom).
    """
    cp = np.asarray(control_points, float)
    n = len(cp)
    s = np.linspace(0.0, 1.0, n_fit)
    y = basis_matrix(n, degree, s) @ cp
    b = basis_matrix(n_target, degree, s)
    rhs = y - np.outer(b[:, 0], cp[0]) - np.outer(b[:, -1], cp[-1])
    inner = np.linalg.lstsq(b[:, 1:-1], rhs, rcond=None)[0]
    return np.vstack([cp[0], inner, cp[-1]])
