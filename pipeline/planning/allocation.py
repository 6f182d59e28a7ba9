"""Stage (ii): segment-wise budget allocation along the optimal graph path.

Each edge ``e = (u_e, v_e)`` of the graph path gets a length budget ``L_e``.
A curve of length ``<= L_e`` from ``u_e`` to ``v_e`` stays inside the ellipse
``E_e = {x : |x - u_e| + |x - v_e| <= L_e}``; a test point ``tau_j`` can be
informed by it when ``d_ej = |tau_j - u_e| + |tau_j - v_e| <= L_e + 2 r_kernel``
with the kernel influence radius ``r_kernel = l sqrt(2 log(s2 / eps))``. With the
smooth coverage indicator ``s_ej(L_e) = sigmoid(-alpha (d_ej - L_e - 2 r_kernel))``
and ``z_j = 1 - prod_e (1 - s_ej)``, the allocation NLP is::

    maximise_L   sum_j w_j z_j(L)          (w_j: the scenario's test weights, else 1)
    subject to   L_e >= |u_e - v_e|,   sum_e L_e <= B

solved with CasADi + IPOPT; the answer is then projected so both constraints
hold exactly in floating point (IPOPT only meets them to its tolerance).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..core import interrupts
from .solver_cache import default_cache

__all__ = ["AllocationResult", "focal_distances", "coverage", "project_allocation", "allocate_budget",
           "proportional_allocation"]


@dataclass
class AllocationResult:
    """Per-edge budgets ``lengths`` (E,) in planning units and solver details.

    ``build_time_s`` is the part of ``runtime_s`` spent constructing the
    (cached) solver. ``covered`` is ``sum_j z_j`` at the answer (0..m); ``lower`` (E,) the edge
    lengths ``|u_e - v_e|``.
    """

    lengths: np.ndarray
    lower: np.ndarray
    covered: float
    status: str
    success: bool
    iterations: int
    runtime_s: float
    build_time_s: float = 0.0

    def as_dict(self) -> dict:
        return {
            "lengths": [float(x) for x in self.lengths],
            "edge_lengths": [float(x) for x in self.lower],
            "sum": float(np.sum(self.lengths)),
            "covered": float(self.covered),
            "status": self.status,
            "success": bool(self.success),
            "iterations": int(self.iterations),
            "runtime_s": float(self.runtime_s),
            "build_time_s": float(self.build_time_s),
        }


def focal_distances(u: np.ndarray, v: np.ndarray, test_points: np.ndarray) -> np.ndarray:
    """``d_ej = |tau_j - u_e| + |tau_j - v_e|`` (E, m) for edges ``u, v`` (E, 2), tests (m, 2)."""
    u = np.asarray(u, float).reshape(-1, 2)
    v = np.asarray(v, float).reshape(-1, 2)
    t = np.asarray(test_points, float).reshape(-1, 2)
    return (np.linalg.norm(t[None] - u[:, None], axis=2)
            + np.linalg.norm(t[None] - v[:, None], axis=2))


def coverage(lengths: np.ndarray, d: np.ndarray, r_kernel: float, alpha: float) -> np.ndarray:
    """Smooth coverage ``z_j`` (m,) of the test points for budgets ``lengths`` (E,).

    ``d`` (E, m) from :func:`focal_distances`. Uses ``sigmoid(-x) = (1 - tanh(x/2)) / 2``
    (overflow-free).
    """
    x = alpha * (d - np.asarray(lengths, float)[:, None] - 2.0 * r_kernel)
    s = 0.5 * (1.0 - np.tanh(0.5 * x))
    return 1.0 - np.prod(1.0 - s, axis=0)


def project_allocation(lengths: np.ndarray, lower: np.ndarray, budget: float) -> np.ndarray:
    """Nearest-in-spirit feasible budgets: ``L >= lower`` and ``sum(L) <= budget`` exactly.

    Clips to ``lower``, then, if the sum exceeds ``budget``, scales the slack
    ``L - lower`` down uniformly (the slack shares are kept). Requires
    ``sum(lower) <= budget``; returns (E,).
    """
    lower = np.asarray(lower, float)
    free = budget - float(np.sum(lower))
    if free < 0:
        raise ValueError(f"edge lengths sum to {np.sum(lower):.12g} > budget {budget:.12g}")
    slack = np.maximum(np.asarray(lengths, float) - lower, 0.0)
    total = float(np.sum(slack))
    if total > free:
        slack *= free / total
    out = lower + slack
    # floating-point guard: shave the rounding excess off the largest slack
    for _ in range(8):
        excess = float(np.sum(out)) - budget
        if excess <= 0:
            break
        i = int(np.argmax(out - lower))
        out[i] = max(lower[i], out[i] - 2.0 * excess - np.spacing(out[i]))
    return out


def proportional_allocation(u: np.ndarray, v: np.ndarray, budget: float) -> AllocationResult:
    """The budget split in proportion to the edge lengths ``|u_e - v_e|`` (E,): no NLP (the
    ablation of stage (ii)). Each edge gets ``budget * |u_e - v_e| / sum |u - v|``."""
    import time

    t0 = time.perf_counter()
    lower = np.linalg.norm(np.asarray(v, float).reshape(-1, 2) - np.asarray(u, float).reshape(-1, 2), axis=1)
    total = float(np.sum(lower))
    lengths = lower * (budget / total) if total > 0 else np.full(len(lower), budget / max(1, len(lower)))
    lengths = project_allocation(np.maximum(lengths, lower), lower, budget)
    return AllocationResult(lengths=lengths, lower=lower, covered=float("nan"), status="edge_length",
                            success=True, iterations=0, runtime_s=time.perf_counter() - t0, build_time_s=0.0)


def allocate_budget(
    u: np.ndarray,
    v: np.ndarray,
    test_points: np.ndarray,
    budget: float,
    r_kernel: float,
    *,
    alpha: float,
    max_iter: int,
    test_weights: np.ndarray | None = None,
    max_stretch: float | None = None,
) -> AllocationResult:
    """Solve the allocation NLP for edges ``u -> v`` (E, 2 each) with IPOPT.

    Parameters
    ----------
    test_points : (m, 2) planning units.
    budget : total length ``B``; must be ``>= sum |u_e - v_e|``.
    r_kernel : kernel influence radius (planning units).
    alpha : sigmoid sharpness (1 / planning units).
    max_iter : IPOPT iteration limit.
    test_weights : (m,) weights of the test points in the coverage (None: all ones).
    max_stretch : cap on ``L_e / |u_e - v_e|`` (None: none; the cap never goes below the edge).

    The initial guess spreads the free budget in proportion to the edge
    lengths. If IPOPT fails its last iterate is still projected and used
    (it is feasible after projection); ``success`` records the failure.
    """
    t0 = time.perf_counter()
    u = np.asarray(u, float).reshape(-1, 2)
    v = np.asarray(v, float).reshape(-1, 2)
    lower = np.linalg.norm(v - u, axis=1)
    n_e = len(lower)
    d = focal_distances(u, v, test_points)
    tw = np.ones(d.shape[1]) if test_weights is None else np.asarray(test_weights, float).reshape(-1)
    free = budget - float(lower.sum())
    if free < 0:
        raise ValueError(f"graph path length {lower.sum():.12g} exceeds the budget {budget:.12g}")
    upper = np.full(n_e, float(budget)) if max_stretch is None else np.minimum(budget, max_stretch * lower)
    upper = np.maximum(upper, lower)
    w = lower / lower.sum() if lower.sum() > 0 else np.full(n_e, 1.0 / n_e)
    x0 = np.minimum(lower + free * w, upper)
    if free <= 1e-12 * max(1.0, budget):
        lengths = project_allocation(lower, lower, budget)
        return AllocationResult(lengths, lower, float(coverage(lengths, d, r_kernel, alpha).sum()),
                                "no_slack", True, 0, time.perf_counter() - t0)

    t1 = time.perf_counter()
    solver = _allocation_solver(n_e, d.shape[1], float(alpha), int(max_iter))
    build = time.perf_counter() - t1
    shifted = (d - 2.0 * r_kernel).reshape(-1, order="F")
    try:
        sol = solver(x0=x0, p=np.concatenate([shifted, tw]), lbx=lower, ubx=upper, lbg=-np.inf, ubg=budget)
        stats = solver.stats()
        x = np.asarray(sol["x"], float).reshape(-1)
    except (RuntimeError, ValueError, ArithmeticError) as exc:
        # a solver that raised: the initial guess (feasible after projection) is the answer
        stats = {"return_status": f"error:{type(exc).__name__}: {str(exc)[:120]}", "success": False,
                 "iter_count": 0}
        x = x0
    interrupts.check(stats.get("return_status"))    # an interrupted solve is not a failed one
    if not np.all(np.isfinite(x)):
        stats = {**stats, "return_status": f"{stats.get('return_status', 'unknown')}:non_finite_iterate",
                 "success": False}
        x = x0
    lengths = project_allocation(np.minimum(x, upper), lower, budget)
    return AllocationResult(
        lengths=lengths,
        lower=lower,
        covered=float(coverage(lengths, d, r_kernel, alpha) @ tw),
        status=str(stats.get("return_status", "unknown")),
        success=bool(stats.get("success", False)),
        iterations=int(stats.get("iter_count", -1)),
        runtime_s=time.perf_counter() - t0,
        build_time_s=build,
    )


def _allocation_solver(n_edges: int, n_test: int, alpha: float, max_iter: int):
    """The IPOPT solver of the allocation NLP for ``n_edges`` edges and ``n_test`` test points.

    Its parameters are ``d_ej - 2 r_kernel`` (E, m), column-major, then the test
    weights (m,), so one built solver serves every path with the same edge count;
    cached per process.
    """
    return default_cache().get(("allocation", n_edges, n_test, alpha, max_iter),
                               lambda: _build_allocation_solver(n_edges, n_test, alpha, max_iter))


def _build_allocation_solver(n_edges: int, n_test: int, alpha: float, max_iter: int):
    """Build the allocation NLP's solver (see :func:`_allocation_solver`)."""
    import casadi as ca

    L = ca.SX.sym("L", n_edges)
    shifted = ca.SX.sym("d", n_edges, n_test)
    tw = ca.SX.sym("w", n_test)
    x = alpha * (shifted - ca.repmat(L, 1, n_test))
    miss = 1.0 - 0.5 * (1.0 - ca.tanh(0.5 * x))
    prod = miss[0, :]
    for e in range(1, n_edges):
        prod = prod * miss[e, :]
    f = -ca.mtimes(1.0 - prod, tw)
    return ca.nlpsol(
        "allocation", "ipopt", {"x": L, "p": ca.vertcat(ca.vec(shifted), tw), "f": f, "g": ca.sum1(L)},
        {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes",
         "ipopt.max_iter": max_iter, "ipopt.linear_solver": "mumps"},
    )
