"""The CasADi/IPOPT spline NLP shared by refinement, the polish and the baselines.

The curve is a clamped B-spline (:mod:`pipeline.planning.bspline`): linear in
its control points ``P``, so every sampled quantity in the NLP is a constant
basis matrix times the decision variables and the CasADi graph stays small.

:class:`SplineNLP` is one CasADi/IPOPT problem *shape* (control points, sample
counts, obstacle counts): it is built once and re-solved with numeric
parameters (endpoints, budget, kernel, test points, obstacles). It serves both
the per-segment refinement (:mod:`pipeline.planning.refinement`, endpoints ``u, v`` and
budget ``L_e``) and the single-spline baseline (:mod:`pipeline.planning.baselines`,
endpoints start/goal and budget ``B``).

The NLP (all lengths in planning units)::

    minimise_P   Tr(K_TT - K_TX (K_XX + s_eps^2 I)^-1 K_XT)     X = B_obj @ P  (N samples)
    subject to   sum_i sqrt(|(D @ P)_i|^2 + delta^2) <= L (1 - length_rtol)
                 h_o(B_obs @ P) >= clearance     for every kept obstacle o
                 domain box on the interior control points
                 P_0 = u, P_{n-1} = v (fixed, not decision variables)

* Objective samples are uniform in the spline parameter at the cell midpoints
  ``s = (i + 1/2) / N`` (so two adjacent segments never both sample their shared
  vertex).
* Length is the length of the *dense output polyline* itself: the curve at
  ``n_length + 1`` uniform parameters, the exact points the planner returns
  (``delta`` > 0 smooths the square root and only over-estimates). So the
  constraint bounds the very polyline the verifier measures, with no
  quadrature error. ``length_form="energy"`` bounds it instead by
  ``sqrt(n_length * sum_i |Delta_i|^2) >= sum_i |Delta_i|`` (Cauchy-Schwarz;
  equal at constant speed), a smooth quadratic form in ``P``.
* Domain: a B-spline lies in the convex hull of its control points, and the
  domain is a box, so bounds on the control points keep the whole curve (and
  its polyline) inside the domain exactly; no sampled domain constraint is
  needed.
* Obstacles, at ``n_obs`` interior samples ``s = (i + 1/2) / n_obs``:
  circles ``|p - c| - r >= clearance`` (signed distance, smooth away from the
  centre); convex polygons either ``"lse"``: ``LSE_beta(face distances) -
  log(k) / beta >= clearance`` (a smooth *lower* bound of the exact
  ``max_faces(n_i . p - o_i)``, so conservative; it also rounds corners, which
  keeps the dense polyline's chords out of the corners) or ``"max"``: the exact
  non-smooth ``max`` (IPOPT copes, but corner switching costs iterations).
  With ``obstacle_form="samples"`` every (sample, obstacle) pair is one
  constraint; with ``"softmin"`` each obstacle is one constraint on
  ``softmin_gamma(h_1..h_nobs) = min h - log(sum exp(-gamma (h_j - min h))) / gamma``,
  which never exceeds ``min_j h_j`` (so it is conservative, by at most
  ``log(n_obs) / gamma``) and is smooth. IPOPT's cost per iteration grows with
  the number of inequality rows, so for small NLPs with hundreds of sample
  rows this is several times cheaper per iteration.
  Unused padded slots hold dummy obstacles that are always satisfied, so one
  built solver serves any obstacle count up to its padded size; polygons are
  padded to a common face count and objective samples to power-of-two slots
  (masked exactly), so one scenario needs only a handful of solver builds.

The pieces (:func:`objective_piece`, :func:`conditioned_objective_piece`,
:func:`length_piece`, :func:`obstacle_piece`) are the CasADi functions the
``composed`` backend calls, cached once per process; the joint polish
(:mod:`pipeline.planning.polish`) builds its NLP from the same pieces. The
objective is an SX graph for a few samples or an exact Hessian, else the NumPy
trace with its analytic gradient (:func:`objective_form`).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..core import interrupts
from ..core.geometry import Circle, Polygon
from .bspline import basis_matrix, dense_parameters, dense_polyline, midpoint_parameters, straight_control_points
from .solver_cache import SolverCache, default_cache
from .trace_callback import TraceCallback

__all__ = [
    "SplineShape",
    "SplineSolveResult",
    "SplineNLP",
    "get_spline_nlp",
    "iterate_recorder",
    "padded_count",
    "obstacle_shape",
    "face_bucket",
    "sample_slots",
    "pack_obstacles",
    "polygon_row",
    "obstacle_row",
    "padding_points",
    "conditioning_parameters",
    "test_sqrt_weights",
    "objective_piece",
    "conditioned_objective_piece",
    "objective_form",
    "CALLBACK_MIN_SAMPLES",
    "length_piece",
    "obstacle_piece",
    "WARM_START_OPTIONS",
    "corridor_rows",
]

#: Smoothing of ``sqrt`` in the polyline length, relative to the segment scale.
_LENGTH_DELTA = 1e-9


def padded_count(n: int) -> int:
    """Padded slot count for ``n`` obstacles: 0, or the next power of two."""
    return 0 if n <= 0 else 1 << int(np.ceil(np.log2(n)))


def face_bucket(k: int, pad: bool = True) -> int:
    """Face count of the solver slot a ``k``-gon goes in: ``k`` itself, or with
    ``pad`` the next power of two (at least 4), so 3- and 4-gons share 4-face
    slots, 5- to 8-gons 8-face slots, and so on."""
    return max(4, padded_count(k)) if pad else int(k)


def obstacle_shape(obstacles, pad: bool = True) -> tuple[int, tuple[tuple[int, int], ...]]:
    """``(n_circle_slots, ((n_faces, n_slots), ...))`` for ``obstacles``.

    Polygons are grouped by :func:`face_bucket`. With ``pad`` the slot counts
    are rounded up to powers of two and face counts bucketed, so the many pruned
    obstacle subsets of one scenario share a few solver shapes; without it (one
    solve over all obstacles, as the direct baseline) groups are exact, which
    keeps a large NLP (hundreds of Arctic pieces) as small as it can be.
    """
    n_c = sum(isinstance(o, Circle) for o in obstacles)
    groups: dict[int, int] = {}
    for o in obstacles:
        if isinstance(o, Polygon):
            k = face_bucket(len(o.vertices), pad)
            groups[k] = groups.get(k, 0) + 1
    if pad:
        n_c = padded_count(n_c)
        groups = {k: padded_count(c) for k, c in groups.items()}
    return n_c, tuple(sorted(groups.items()))


def sample_slots(n: int) -> int:
    """Objective-sample slots for ``n`` active samples: the next power of two (>= 4)."""
    return max(4, padded_count(int(n)))


@dataclass(frozen=True)
class SplineShape:
    """Everything that fixes the structure (not the data) of one spline NLP.

    Attributes
    ----------
    n_control, degree : int
        Spline size.
    n_samples : int
        Objective-sample *slots*; a solve uses any ``n_active <= n_samples`` of
        them (the rest are masked out exactly, see :meth:`SplineNLP.solve`).
    n_obs, n_length, n_test : int
        Obstacle samples, pieces of the dense polyline, number of test points m.
    n_circles : int
        Circle slots.
    polygons : tuple
        Polygon slots ``((n_faces, n_slots), ...)``.
    polygon_form : str
        ``"lse"`` or ``"max"`` (see the module docstring).
    hessian : str
        ``"exact"`` or ``"limited-memory"``.
    length_form : str
        ``"polyline"`` or ``"energy"`` (see the module docstring).
    backend : str
        ``"sx"`` (one scalar graph, inlined), ``"mx"`` (constraints as one SX
        function, objective a matrix graph whose solve is one linear-solver
        node, which keeps building the NLP cheap for large N such as the
        single-spline baseline's 60 samples) or ``"composed"`` (an MX graph
        calling cached SX pieces: the objective, the length and one function
        per obstacle kind, each called once per slot; the pieces and their
        derivatives are built once per process, so a new obstacle count builds
        in milliseconds and evaluates as fast as ``"sx"``).
    obstacle_form : str
        ``"samples"`` (one constraint per obstacle sample and obstacle) or
        ``"softmin"`` (one constraint per obstacle: a smooth lower bound of the
        minimum over its samples, see the module docstring).
    n_cond : int
        Conditioning slots: with ``n_cond > 0`` (composed backend only) the
        objective is the posterior trace given the own samples *and* ``n_cond``
        fixed points ``Z`` (other segments' samples), through the posterior
        kernel given ``Z``.
    corridor : bool
        With ``corridor`` (composed backend only) the NLP has ``2 (n_control - 2)``
        linear rows more: each interior control point's coordinates ``(t, n)`` in the
        frame of the edge ``u -> v`` (``t`` along it, ``n`` across it), bounded per solve
        to the rectangle ``[-r, |uv| + r] x [-r, r]`` (:meth:`SplineNLP.solve`'s
        ``corridor=r``). The rectangle is convex and holds ``u`` and ``v``, so by the
        convex-hull property of the clamped B-spline the whole curve stays in it, and
        obstacles that miss it can be pruned safely
        (:func:`pipeline.planning.refinement.corridor_indices`).
    """

    n_control: int
    degree: int
    n_samples: int
    n_obs: int
    n_length: int
    n_test: int
    n_circles: int
    polygons: tuple
    polygon_form: str = "lse"
    hessian: str = "exact"
    length_form: str = "polyline"
    backend: str = "sx"
    obstacle_form: str = "samples"
    n_cond: int = 0
    corridor: bool = False


@dataclass
class SplineSolveResult:
    """One IPOPT solve: full control points (n_control, 2), status and timings.

    ``lam_x`` (2 (n_control - 2),) and ``lam_g`` (1 + obstacle rows,) are IPOPT's
    final multipliers of the bounds and constraints, the warm start of a re-solve
    of the same NLP (:meth:`SplineNLP.solve`'s ``warm_start``).
    """

    control_points: np.ndarray
    status: str
    success: bool
    iterations: int
    objective: float
    solve_time_s: float
    lam_x: np.ndarray | None = None
    lam_g: np.ndarray | None = None


#: IPOPT options of a warm-started re-solve (:meth:`SplineNLP.solve` with ``warm_start``):
#: start from the given primal point and multipliers, barely pushed off the bounds, with a
#: small barrier parameter, so a nearby problem (a slightly longer length bound) converges in
#: a few iterations instead of re-entering the interior from scratch.
WARM_START_OPTIONS = {
    "warm_start_init_point": "yes",
    "warm_start_bound_push": 1e-6,
    "warm_start_bound_frac": 1e-6,
    "warm_start_slack_bound_push": 1e-6,
    "warm_start_slack_bound_frac": 1e-6,
    "warm_start_mult_bound_push": 1e-6,
    "mu_init": 1e-5,
}


def corridor_rows(ca, z, u, v, n_free: int):
    """Edge-frame coordinates ``(t_1..t_k, n_1..n_k)`` (2 k,) of the ``k = n_free`` points ``z``
    (row-major, 2 k; CasADi) relative to ``u`` (2,): ``t`` along ``(v - u) / |v - u|``, ``n``
    along its left normal (planning units). The corridor rows of a segment NLP (its interior
    control points) and of the joint polish (also its free junctions, with the old ends as
    constant ``u``, ``v``)."""
    d = v - u
    e = d / ca.sqrt(ca.dot(d, d) + 1e-300)
    p = ca.reshape(z, 2, n_free)                   # (2, k): columns are points
    rel = p - ca.repmat(u, 1, n_free)
    t = e[0] * rel[0, :] + e[1] * rel[1, :]
    nrm = -e[1] * rel[0, :] + e[0] * rel[1, :]
    return ca.vertcat(t.T, nrm.T)


def iterate_recorder(n_x: int, n_g: int, n_p: int):
    """A ``casadi.Callback`` for nlpsol's ``iteration_callback``: each IPOPT iteration calls
    its ``sink(x (n_x,), f)`` (when set) with the current iterate; never stops the solver."""
    import casadi as ca

    class IterateRecorder(ca.Callback):
        def __init__(self):
            ca.Callback.__init__(self)
            self.sink = None
            self.construct("iterate_recorder", {})

        def get_n_in(self):
            return ca.nlpsol_n_out()

        def get_n_out(self):
            return 1

        def get_name_in(self, i):
            return ca.nlpsol_out(i)

        def get_name_out(self, i):
            return "ret"

        def get_sparsity_in(self, i):
            size = {"x": n_x, "f": 1, "g": n_g, "lam_x": n_x, "lam_g": n_g, "lam_p": n_p}[ca.nlpsol_out(i)]
            return ca.Sparsity.dense(size, 1)

        def eval(self, arg):
            if self.sink is not None:
                self.sink(np.asarray(arg[0], float).reshape(-1), float(arg[1]))
            return [0]

    return IterateRecorder()


def _kernel_sym(ca, a, b, lengthscale, variance):
    """Symbolic SE kernel matrix between ``a`` (p, 2) and ``b`` (q, 2)."""
    p, q = a.shape[0], b.shape[0]
    dx = ca.repmat(a[:, 0], 1, q) - ca.repmat(b[:, 0].T, p, 1)
    dy = ca.repmat(a[:, 1], 1, q) - ca.repmat(b[:, 1].T, p, 1)
    return variance * ca.exp(-(dx * dx + dy * dy) / (2.0 * lengthscale**2))


def _cholesky_sym(ca, k):
    """Lower Cholesky factor of a symbolic SPD matrix ``k`` (N, N), as rows of SX entries."""
    n = k.shape[0]
    low = [[None] * n for _ in range(n)]
    for j in range(n):
        s = k[j, j]
        for p in range(j):
            s = s - low[j][p] * low[j][p]
        low[j][j] = ca.sqrt(s)
        for i in range(j + 1, n):
            s = k[i, j]
            for p in range(j):
                s = s - low[i][p] * low[j][p]
            low[i][j] = s / low[j][j]
    return low


def _forward_substitute(ca, low, b):
    """``L^-1 b`` for the factor ``low`` of :func:`_cholesky_sym` and ``b`` (N, m)."""
    rows = []
    for i in range(len(low)):
        r = b[i, :]
        for p in range(i):
            r = r - low[i][p] * rows[p]
        rows.append(r / low[i][i])
    return ca.vertcat(*rows)


def _objective_expr(ca, ctrl, kern, tp, sw, w, bobj, linsol):
    """Weighted posterior trace at ``tp`` (m, 2) given the active objective samples ``B_obj @ ctrl``.

    ``ctrl`` (n, 2), ``kern`` = (l, s2, noise), ``sw`` (m,) the square roots of
    the test weights (ones: the plain trace), mask ``w`` (N,), ``bobj`` (N, n);
    SX or MX. The weighted trace ``sum_j w_j var_j`` scales column ``j`` of
    ``K_XT`` by ``sqrt(w_j)`` and the prior by ``sum_j w_j``. ``linsol`` None:
    explicit symbolic Cholesky (SX); else the name of a CasADi linear solver (MX).
    """
    x = ca.mtimes(bobj, ctrl)                                   # (N, 2)
    ww = ca.mtimes(w, w.T)
    kxx = ww * _kernel_sym(ca, x, x, kern[0], kern[1]) + ca.diag(w * kern[2] + (1 - w))
    kxt = ca.mtimes(w, sw.T) * _kernel_sym(ca, x, tp, kern[0], kern[1])      # (N, m), rank-one mask x weights
    prior = ca.sumsqr(sw) * kern[1]
    if linsol is None:
        # scalar graph: explicit Cholesky K = L L^T and Y = L^-1 K_XT, so the
        # reduction is |Y|_F^2; ~2x smaller to build and to evaluate than a
        # symbolic ca.solve, same values
        return prior - ca.sumsqr(_forward_substitute(ca, _cholesky_sym(ca, kxx), kxt))
    sol = ca.solve(kxx, kxt, linsol, {})
    return prior - ca.sum1(ca.sum2(kxt * sol))


def _length_expr(ca, ctrl, u, v, d_len, form):
    """Length bound of the dense polyline of ``ctrl`` (n, 2); ``d_len`` (n_length, n)."""
    scale2 = ca.sumsqr(v - u) + 1.0
    if form == "polyline":
        diffs = ca.mtimes(ca.DM(d_len), ctrl)
        return ca.sum1(ca.sqrt(ca.sum2(diffs * diffs) + _LENGTH_DELTA**2 * scale2))
    # energy: sum_i |(D P)_i|^2 = sum over x, y of P^T (D^T D) P, a constant
    # (n, n) form, so the graph does not grow with n_length
    gram = ca.DM(d_len.T @ d_len)
    return ca.sqrt(d_len.shape[0] * ca.sum1(ca.sum2(ctrl * ca.mtimes(gram, ctrl))) + _LENGTH_DELTA**2 * scale2)


def _aggregate(ca, h, gamma, obstacle_form):
    """Constraint rows of one obstacle from its sample clearances ``h`` (n_obs, 1)."""
    if obstacle_form == "samples":
        return h
    m = ca.mmin(h)
    return m - ca.log(ca.sum1(ca.exp(-gamma * (h - m)))) / gamma


def _circle_rows(ca, xo, c, gamma, obstacle_form):
    """Clearances of the samples ``xo`` (n_obs, 2) from the circle ``c`` = (cx, cy, r)."""
    dx = xo[:, 0] - c[0]
    dy = xo[:, 1] - c[1]
    return _aggregate(ca, ca.sqrt(dx * dx + dy * dy + 1e-12) - c[2], gamma, obstacle_form)


def _polygon_rows(ca, xo, row, k, beta, gamma, polygon_form, obstacle_form):
    """Clearances of the samples ``xo`` (n_obs, 2) from a ``k``-face polygon ``row`` =
    (nx_1..k, ny_1..k, o_1..k), by the LSE or exact max over its faces."""
    n_obs = xo.shape[0]
    nx, ny, off = row[0:k], row[k:2 * k], row[2 * k:3 * k]
    nx, ny, off = (ca.reshape(a, 1, k) for a in (nx, ny, off))
    fd = ca.mtimes(xo[:, 0], nx) + ca.mtimes(xo[:, 1], ny) - ca.repmat(off, n_obs, 1)
    rows = []
    for j in range(n_obs):
        r = fd[j, :]
        m = ca.mmax(r)
        rows.append(m if polygon_form == "max" else m + (ca.log(ca.sum2(ca.exp(beta * (r - m)))) - np.log(k)) / beta)
    return _aggregate(ca, ca.vertcat(*rows), gamma, obstacle_form)


def _objective_function(ca, n_control, n_samples, n_test):
    """SX function ``(ctrl (n, 2), kern (3,), T (m, 2), sw (m,), w (N,), B_obj (N, n)) -> trace``."""
    ctrl = ca.SX.sym("ctrl", n_control, 2)
    kern = ca.SX.sym("kern", 3)
    tp = ca.SX.sym("T", n_test, 2)
    sw = ca.SX.sym("sw", n_test)
    w = ca.SX.sym("w", n_samples)
    bobj = ca.SX.sym("Bobj", n_samples, n_control)
    return ca.Function("trace", [ctrl, kern, tp, sw, w, bobj],
                       [_objective_expr(ca, ctrl, kern, tp, sw, w, bobj, None)])


def _conditioned_objective_function(ca, n_control, n_samples, n_test, n_cond):
    """SX function ``(ctrl, kern, T, sw, w, B_obj, Z (M, 2), P (M, M), Q (M, m), c) -> trace``.

    The (weighted, ``sw`` as in :func:`_objective_expr`; ``Q`` and ``c`` weighted
    the same way by :func:`conditioning_parameters`) posterior trace at ``T``
    given fixed points ``Z_all`` and the active own
    samples ``X = B_obj @ ctrl``, by block inversion with ``A = K_{Z_all Z_all} +
    s_eps^2 I``: ``m s2 - c - Tr(R^T S^-1 R)`` with ``c = Tr(K_TZ A^-1 K_ZT)``,
    ``S = K_XX + s_eps^2 I - K_XZ P K_ZX`` and ``R = K_XT - K_XZ Q``, where ``Z``
    are the fixed points *near* the segment, ``P`` the block of ``A^-1`` on them
    and ``Q`` the rows of ``A^-1 K_ZT`` on them (numeric; see
    :func:`conditioning_parameters`). Exact when the far points' kernel with the
    curve vanishes. Unused ``Z`` slots: far-away points with zero ``P`` and ``Q``
    rows; masked samples as in the plain objective.
    """
    ctrl = ca.SX.sym("ctrl", n_control, 2)
    kern = ca.SX.sym("kern", 3)
    tp = ca.SX.sym("T", n_test, 2)
    sw = ca.SX.sym("sw", n_test)
    w = ca.SX.sym("w", n_samples)
    bobj = ca.SX.sym("Bobj", n_samples, n_control)
    z = ca.SX.sym("Z", n_cond, 2)
    pm = ca.SX.sym("P", n_cond, n_cond)
    qm = ca.SX.sym("Q", n_cond, n_test)
    c = ca.SX.sym("c")
    x = ca.mtimes(bobj, ctrl)
    ww = ca.mtimes(w, w.T)
    kxx = ww * _kernel_sym(ca, x, x, kern[0], kern[1]) + ca.diag(w * kern[2] + (1 - w))
    kxt = ca.mtimes(w, sw.T) * _kernel_sym(ca, x, tp, kern[0], kern[1])
    kzx = _kernel_sym(ca, z, x, kern[0], kern[1]) * ca.repmat(w.T, n_cond, 1)     # (M, N)
    s_mat = kxx - ca.mtimes(kzx.T, ca.mtimes(pm, kzx))
    r = kxt - ca.mtimes(kzx.T, qm)
    y = _forward_substitute(ca, _cholesky_sym(ca, s_mat), r)
    f = ca.sumsqr(sw) * kern[1] - c - ca.sumsqr(y)
    return ca.Function("trace_cond", [ctrl, kern, tp, sw, w, bobj, z, pm, qm, c], [f])


def padding_points(n: int) -> np.ndarray:
    """``n`` points (n, 2) far from any map (x = 1e4 + 1e3 i, y = 1e4 planning units).

    Fill for unused sample or conditioning slots: their kernel with any real
    point underflows to zero, so a slot holding one adds nothing to a trace.
    """
    return np.stack([1e4 + 1e3 * np.arange(n), np.full(n, 1e4)], axis=1)


def conditioning_parameters(kernel, others: np.ndarray, test_points: np.ndarray, n_cond: int,
                            near: np.ndarray | None = None, test_weights: np.ndarray | None = None):
    """Numeric ``(Z (M, 2), P (M, M), Q (M, m), c)`` for fixed points ``others`` (k, 2).

    ``near`` (k,) bool selects the points kept in ``Z`` (at most ``n_cond``; default
    all); the others still count through ``c`` and the rows of ``A^-1``. With
    ``test_weights`` (m,), column ``j`` of ``K_ZT`` is scaled by ``sqrt(w_j)`` (the
    weighted trace of the conditioned objective).
    """
    others = np.asarray(others, float).reshape(-1, 2)
    t = np.asarray(test_points, float).reshape(-1, 2)
    sw = test_sqrt_weights(t, test_weights)
    near = np.ones(len(others), bool) if near is None else np.asarray(near, bool)
    idx = np.flatnonzero(near)
    if len(idx) > n_cond:
        raise ValueError(f"{len(idx)} conditioning points exceed {n_cond} slots")
    z = padding_points(n_cond)
    p = np.zeros((n_cond, n_cond))
    q = np.zeros((n_cond, len(t)))
    c = 0.0
    if len(others):
        a = kernel(others, others) + kernel.noise_variance * np.eye(len(others))
        ainv = np.linalg.inv(a)
        kzt = kernel(others, t) * sw[None, :]
        akt = ainv @ kzt
        c = float(np.sum(kzt * akt))
        z[:len(idx)] = others[idx]
        p[:len(idx), :len(idx)] = ainv[np.ix_(idx, idx)]
        q[:len(idx)] = akt[idx]
    return z, p, q, np.array([c])


def test_sqrt_weights(test_points: np.ndarray, test_weights: np.ndarray | None) -> np.ndarray:
    """Square roots (m,) of the test weights (ones when None): the objective pieces' ``sw`` input."""
    m = len(np.asarray(test_points).reshape(-1, 2))
    if test_weights is None:
        return np.ones(m)
    w = np.asarray(test_weights, float).reshape(-1)
    if len(w) != m or np.any(~np.isfinite(w)) or np.any(w < 0):
        raise ValueError(f"test weights must be {m} finite non-negative numbers")
    return np.sqrt(w)


def _length_function(ca, n_control, d_len, form):
    """SX function ``(ctrl (n, 2), u (2,), v (2,)) -> length bound``."""
    ctrl = ca.SX.sym("ctrl", n_control, 2)
    u = ca.SX.sym("u", 2)
    v = ca.SX.sym("v", 2)
    return ca.Function("length", [ctrl, u, v], [_length_expr(ca, ctrl, u, v, d_len, form)])


def _obstacle_function(ca, kind, b_obs, polygon_form, obstacle_form):
    """SX function ``(ctrl (n, 2), obstacle (w,), (beta, gamma)) -> clearance rows`` for one
    circle (``kind == "circle"``, w = 3) or one ``kind``-face polygon (w = 3 kind)."""
    ctrl = ca.SX.sym("ctrl", b_obs.shape[1], 2)
    width = 3 if kind == "circle" else 3 * int(kind)
    ob = ca.SX.sym("ob", width)
    sharp = ca.SX.sym("sharp", 2)
    xo = ca.mtimes(ca.DM(b_obs), ctrl)
    if kind == "circle":
        rows = _circle_rows(ca, xo, ob, sharp[1], obstacle_form)
    else:
        rows = _polygon_rows(ca, xo, ob, int(kind), sharp[0], sharp[1], polygon_form, obstacle_form)
    # jac_penalty 0: derivatives through the full (small, dense) Jacobian
    return ca.Function(f"obs_{kind}", [ctrl, ob, sharp], [rows], {"jac_penalty": 0})


def _cached_piece(key: tuple, build):
    """The SX piece ``key`` from the process's solver cache (``build()`` on a miss)."""
    return default_cache().get(("piece",) + tuple(key), build)


#: Sample slots from which the NumPy objective (:mod:`pipeline.planning.trace_callback`) replaces
#: the SX one. Measured on this project's machine (value and gradient, 35 test points): 16 slots
#: 0.66 ms (SX) against 0.72 ms (NumPy, mostly the Python call), 64 slots 13 ms against 0.6 ms.
CALLBACK_MIN_SAMPLES = 32


def objective_form(n_samples: int, hessian: str) -> str:
    """``"callback"`` (NumPy objective) for a limited-memory Hessian and at least
    :data:`CALLBACK_MIN_SAMPLES` sample slots, else ``"sx"`` (the scalar graph, which an
    exact Hessian needs and which is as fast for a few samples)."""
    return "callback" if hessian == "limited-memory" and n_samples >= CALLBACK_MIN_SAMPLES else "sx"


def objective_piece(n_control: int, n_samples: int, n_test: int, form: str = "callback"):
    """Cached CasADi function ``(ctrl, kern, T, sw, w, B_obj) -> trace``: the (weighted) posterior trace.

    Inputs: control points ``ctrl`` (n_control, 2) (planning units), kernel
    ``kern = (lengthscale, variance, noise_variance)`` (3,), test points ``T``
    (n_test, 2), the square roots ``sw`` (n_test,) of the test weights
    (:func:`test_sqrt_weights`; ones for the plain trace), sample mask ``w``
    (n_samples,) of zeros and ones, objective basis ``B_obj`` (n_samples,
    n_control); the samples are ``B_obj @ ctrl``. Output:
    ``sum_j sw_j^2 (K_TT - K_TX (K_XX + noise I)^-1 K_XT)_jj`` over the unmasked
    samples (variance units). An identity ``B_obj`` (n_control = n_samples) takes the
    sample points themselves as ``ctrl``. ``form`` ``"callback"``: NumPy with the
    analytic gradient (:mod:`pipeline.planning.trace_callback`; first derivatives
    only, for a limited-memory Hessian); ``"sx"``: the scalar graph (any order of
    derivative, for an exact Hessian). Same values.
    """
    import casadi as ca

    if form == "callback":
        return _cached_piece(("objective_cb", n_control, n_samples, n_test),
                             lambda: TraceCallback.function(n_control, n_samples, n_test))
    return _cached_piece(("objective", n_control, n_samples, n_test),
                         lambda: _objective_function(ca, n_control, n_samples, n_test))


def conditioned_objective_piece(n_control: int, n_samples: int, n_test: int, n_cond: int,
                                form: str = "callback"):
    """Cached CasADi function ``(ctrl, kern, T, sw, w, B_obj, Z, P, Q, c) -> trace``: the
    (weighted) posterior trace given the own samples and ``n_cond`` fixed points.

    The first six inputs are those of :func:`objective_piece`; ``Z`` (n_cond, 2),
    ``P`` (n_cond, n_cond), ``Q`` (n_cond, n_test) and ``c`` (1,) come from
    :func:`conditioning_parameters`. ``form`` as in :func:`objective_piece`.
    """
    import casadi as ca

    if form == "callback":
        return _cached_piece(("objective_cond_cb", n_control, n_samples, n_test, n_cond),
                             lambda: TraceCallback.function(n_control, n_samples, n_test, n_cond))
    return _cached_piece(("objective_cond", n_control, n_samples, n_test, n_cond),
                         lambda: _conditioned_objective_function(ca, n_control, n_samples, n_test, n_cond))


def length_piece(n_control: int, degree: int, n_length: int, form: str):
    """Cached CasADi function ``(ctrl (n_control, 2), u (2,), v (2,)) -> length bound``.

    The bound (planning units) on the length of the dense output polyline
    (:func:`~pipeline.planning.bspline.dense_polyline` with ``n_length`` pieces):
    ``form`` ``"polyline"`` (its smoothed length) or ``"energy"`` (the
    Cauchy-Schwarz bound, see the module docstring). ``u, v`` only set the scale
    of the square root's smoothing.
    """
    import casadi as ca

    def build():
        d_len = np.diff(basis_matrix(n_control, degree, dense_parameters(n_length)), axis=0)
        return _length_function(ca, n_control, d_len, form)

    return _cached_piece(("length", n_control, degree, n_length, form), build)


def obstacle_piece(kind, n_control: int, degree: int, n_obs: int, polygon_form: str, obstacle_form: str):
    """Cached CasADi function ``(ctrl (n_control, 2), row (w,), (beta, gamma)) -> clearances``.

    One obstacle, sampled at ``n_obs`` :func:`~pipeline.planning.bspline.midpoint_parameters`
    of the curve: ``kind`` ``"circle"`` (``row = (cx, cy, r)``, w = 3) or an int
    ``K``, a K-face polygon (``row`` from :func:`polygon_row`, w = 3 K). ``beta``
    and ``gamma`` (1 / planning units) are the LSE and softmin sharpness. Output:
    ``n_obs`` clearance rows (``obstacle_form == "samples"``) or one
    (``"softmin"``), in planning units; feasible where ``>= clearance``.
    """
    import casadi as ca

    def build():
        b_obs = basis_matrix(n_control, degree, midpoint_parameters(n_obs))
        return _obstacle_function(ca, kind, b_obs, polygon_form, obstacle_form)

    return _cached_piece(("obstacle", kind, n_control, degree, n_obs, polygon_form, obstacle_form), build)


class SplineNLP:
    """A built CasADi ``nlpsol`` for one :class:`SplineShape`, re-solved with parameters.

    Parameters of the NLP (not rebuilt between solves), in this order: endpoints
    ``u, v`` (2,), kernel ``(l, s2, noise)``, LSE sharpness ``beta`` (1 / planning
    units), test points (m, 2), sample mask ``w`` (N,) and objective basis
    ``B_obj`` (N, n_control), circles (slots, 3) as ``(cx, cy, r)``, then per
    polygon group (slots, 3 K) as ``(nx_1..K, ny_1..K, o_1..K)``.

    Masked samples (``w_i = 0``) are removed exactly: the kernel matrix is
    ``(w w^T) * K_XX + diag(w s_eps^2 + (1 - w))`` and ``K_XT`` has its row
    zeroed, so a masked sample contributes nothing to the trace.
    """

    def __init__(self, shape: SplineShape, max_iter: int, tol: float,
                 ipopt_options: dict | None = None, record_iterates: bool = False):
        import casadi as ca

        t0 = time.perf_counter()
        self.shape = sh = shape
        n, d = sh.n_control, sh.degree
        n_free = n - 2
        self._b_obs = basis_matrix(n, d, midpoint_parameters(sh.n_obs))
        b_len = basis_matrix(n, d, dense_parameters(sh.n_length))
        d_len = np.diff(b_len, axis=0)

        z = ca.SX.sym("z", 2 * n_free)          # interior control points, row-major
        u = ca.SX.sym("u", 2)
        v = ca.SX.sym("v", 2)
        kern = ca.SX.sym("kern", 3)             # l, s2, noise
        beta_all = ca.SX.sym("beta", 2)         # LSE sharpness over faces, softmin over samples
        beta, gamma = beta_all[0], beta_all[1]
        tp = ca.SX.sym("T", sh.n_test, 2)
        sw = ca.SX.sym("sw", sh.n_test)           # square roots of the test weights
        w = ca.SX.sym("w", sh.n_samples)
        bobj = ca.SX.sym("Bobj", sh.n_samples, n)
        circ = ca.SX.sym("circ", sh.n_circles, 3)
        polys = [ca.SX.sym(f"poly{k}", slots, 3 * k) for k, slots in sh.polygons]
        ctrl = ca.vertcat(u.T, ca.reshape(z, 2, n_free).T, v.T)   # (n, 2)

        for name, value, allowed in (("length_form", sh.length_form, ("polyline", "energy")),
                                     ("polygon_form", sh.polygon_form, ("lse", "max")),
                                     ("obstacle_form", sh.obstacle_form, ("samples", "softmin")),
                                     ("backend", sh.backend, ("sx", "mx", "composed"))):
            if value not in allowed:
                raise ValueError(f"unknown {name} {value!r}; choose one of {allowed}")
        params = [u, v, kern, beta_all, ca.vec(tp), sw, w, ca.vec(bobj), ca.vec(circ)] + [ca.vec(p) for p in polys]
        if sh.n_cond:
            if sh.backend != "composed":
                raise ValueError("conditioning (n_cond > 0) needs the composed backend")
            params += [ca.SX.sym("Z", sh.n_cond * 2), ca.SX.sym("P", sh.n_cond ** 2),
                       ca.SX.sym("Q", sh.n_cond * sh.n_test), ca.SX.sym("c", 1)]
        if sh.corridor and sh.backend != "composed":
            raise ValueError("a corridor needs the composed backend")
        sizes = np.cumsum([0] + [int(p.numel()) for p in params])
        if sh.backend == "composed":
            nlp = self._composed_nlp(ca, sizes)
        else:
            g = [_length_expr(ca, ctrl, u, v, d_len, sh.length_form)]
            xo = ca.mtimes(ca.DM(self._b_obs), ctrl)                    # (n_obs, 2)
            g += [_circle_rows(ca, xo, circ[i, :], gamma, sh.obstacle_form) for i in range(sh.n_circles)]
            for (k, slots), poly in zip(sh.polygons, polys):
                g += [_polygon_rows(ca, xo, poly[i, :], k, beta, gamma, sh.polygon_form, sh.obstacle_form)
                      for i in range(slots)]
            p_all = ca.vertcat(*params)
            g_all = ca.vertcat(*g)
            if sh.backend == "sx":
                f = _objective_expr(ca, ctrl, kern, tp, sw, w, bobj, None)
                nlp = {"x": z, "p": p_all, "f": f, "g": g_all}
            else:
                # constraints stay a (fast) SX function; the objective is an MX graph
                # whose solve is a single linear-solver node
                g_fun = ca.Function("g", [z, p_all], [g_all])
                zm = ca.MX.sym("z", z.shape[0])
                pm = ca.MX.sym("p", p_all.shape[0])
                part = [pm[int(sizes[i]):int(sizes[i + 1])] for i in range(8)]
                ctrl_m = ca.vertcat(part[0].T, ca.reshape(zm, 2, n_free).T, part[1].T)
                f = _objective_expr(ca, ctrl_m, part[2], ca.reshape(part[4], sh.n_test, 2), part[5], part[6],
                                    ca.reshape(part[7], sh.n_samples, n), "ldl")
                nlp = {"x": zm, "p": pm, "f": f, "g": g_fun(zm, pm)}
        self._n_g_obs = sh.n_circles + sum(slots for _, slots in sh.polygons)
        if sh.obstacle_form == "samples":
            self._n_g_obs *= sh.n_obs
        opts = {
            "print_time": False,
            # a trial point where the objective is NaN is IPOPT's business (it backtracks);
            # CasADi's per-evaluation warning would only flood the stage's log
            "show_eval_warnings": False,
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "ipopt.max_iter": int(max_iter),
            "ipopt.tol": float(tol),
            "ipopt.constr_viol_tol": 1e-8,
            "ipopt.hessian_approximation": sh.hessian,
            "ipopt.linear_solver": "mumps",
        }
        opts.update({f"ipopt.{k}": v for k, v in (ipopt_options or {}).items()})
        #: with ``record_iterates``, a ``casadi.Callback`` called at every IPOPT iteration;
        #: :meth:`solve`'s ``on_iterate`` receives the iterate's control points
        self.recorder = None
        if record_iterates:
            n_p = int(nlp["p"].numel())
            self.recorder = iterate_recorder(2 * n_free, int(nlp["g"].numel()), n_p)
            opts["iteration_callback"] = self.recorder
        self._nlp, self._opts = nlp, opts
        self._solver = ca.nlpsol("spline_ipp", "ipopt", nlp, opts)
        self._warm_solver = None
        self._ca = ca
        self.build_time_s = time.perf_counter() - t0

    def _solver_for(self, warm: bool):
        """The cold solver, or (``warm``) the warm-start one (built on first use)."""
        if not warm:
            return self._solver
        if self._warm_solver is None:
            opts = {**self._opts, **{f"ipopt.{k}": v for k, v in WARM_START_OPTIONS.items()}}
            self._warm_solver = self._ca.nlpsol("spline_ipp_warm", "ipopt", self._nlp, opts)
        return self._warm_solver

    def _composed_nlp(self, ca, sizes) -> dict:
        """The NLP as an MX graph of the cached SX pieces (:func:`objective_piece`,
        :func:`length_piece`, :func:`obstacle_piece`).

        The objective, the length and one obstacle of each kind are SX
        functions shared by every shape with the same sizes, so their
        derivatives are generated once per process; a new obstacle count only
        costs a new MX wrapper and IPOPT set-up.
        """
        sh = self.shape
        n, d, n_free = sh.n_control, sh.degree, sh.n_control - 2
        zm = ca.MX.sym("z", 2 * n_free)
        pm = ca.MX.sym("p", int(sizes[-1]))
        part = [pm[int(sizes[i]):int(sizes[i + 1])] for i in range(len(sizes) - 1)]
        u, v, kern, beta_all = part[0], part[1], part[2], part[3]
        ctrl = ca.vertcat(u.T, ca.reshape(zm, 2, n_free).T, v.T)
        form = objective_form(sh.n_samples, sh.hessian)
        if sh.n_cond:
            m_c = sh.n_cond
            zc, pc, qc, cc = part[-4], part[-3], part[-2], part[-1]
            f = conditioned_objective_piece(n, sh.n_samples, sh.n_test, m_c, form)(
                ctrl, kern, ca.reshape(part[4], sh.n_test, 2), part[5], part[6],
                ca.reshape(part[7], sh.n_samples, n),
                ca.reshape(zc, m_c, 2), ca.reshape(pc, m_c, m_c), ca.reshape(qc, m_c, sh.n_test), cc)
        else:
            f = objective_piece(n, sh.n_samples, sh.n_test, form)(
                ctrl, kern, ca.reshape(part[4], sh.n_test, 2), part[5], part[6],
                ca.reshape(part[7], sh.n_samples, n))
        g = [length_piece(n, d, sh.n_length, sh.length_form)(ctrl, u, v)]
        groups = [("circle", 3, sh.n_circles, part[8])]
        groups += [(k, 3 * k, slots, part[9 + i]) for i, (k, slots) in enumerate(sh.polygons)]
        for kind, width, slots, values in groups:
            if slots == 0:
                continue
            fun = obstacle_piece(kind, n, d, sh.n_obs, sh.polygon_form, sh.obstacle_form)
            # one call node per slot: its Jacobian is the piece's own cached
            # Jacobian (a Function.map would be differentiated direction by
            # direction, ~4x slower to evaluate here)
            table = ca.reshape(values, slots, width).T                        # (width, slots)
            g += [fun(ctrl, table[:, i], beta_all) for i in range(slots)]
        if sh.corridor:
            g.append(corridor_rows(ca, zm, u, v, n_free))
        return {"x": zm, "p": pm, "f": f, "g": ca.vertcat(*g)}

    def objective_parameters(self, n_active: int) -> tuple[np.ndarray, np.ndarray]:
        """Mask ``w`` (N,) and basis ``B_obj`` (N, n_control) for ``n_active`` samples
        at the cell midpoints ``s = (i + 1/2) / n_active``."""
        sh = self.shape
        if not 1 <= n_active <= sh.n_samples:
            raise ValueError(f"n_active must lie in [1, {sh.n_samples}], got {n_active}")
        w = np.zeros(sh.n_samples)
        w[:n_active] = 1.0
        b = np.zeros((sh.n_samples, sh.n_control))
        b[:n_active] = basis_matrix(sh.n_control, sh.degree, midpoint_parameters(n_active))
        return w, b

    def solve(
        self,
        u: np.ndarray,
        v: np.ndarray,
        budget: float,
        kernel,
        test_points: np.ndarray,
        obstacles,
        domain,
        *,
        clearance: float,
        beta: float,
        length_rtol: float,
        gamma: float | None = None,
        init_control_points: np.ndarray | None = None,
        n_active: int | None = None,
        condition: tuple | None = None,
        test_weights: np.ndarray | None = None,
        warm_start: tuple | None = None,
        on_iterate=None,
        corridor: float | None = None,
    ) -> SplineSolveResult:
        """Solve for the spline from ``u`` to ``v`` with polyline length <= ``budget``.

        ``obstacles`` must fit the padded slots of this shape; ``domain`` a
        :class:`~pipeline.core.geometry.Domain`. ``init_control_points`` (n, 2)
        defaults to the straight segment; only its interior rows are used.
        ``n_active`` objective samples are used (default: all slots). ``beta``
        (1 / planning units) is the LSE sharpness over polygon faces; ``gamma``
        (1 / planning units) the softmin sharpness over obstacle samples, needed
        when the shape's ``obstacle_form`` is ``"softmin"``. ``test_weights`` (m,)
        weight the test points in the objective (None: the plain trace); a
        ``condition`` must have been built with the same weights.

        ``warm_start`` ``(lam_x, lam_g)``: the multipliers of an earlier solve of this NLP
        (:class:`SplineSolveResult`), with ``init_control_points`` its solution: IPOPT
        then starts from that primal-dual point (:data:`WARM_START_OPTIONS`).
        ``on_iterate(control_points (n, 2))``: called at every IPOPT iteration (the NLP
        must be built with ``record_iterates``). ``corridor`` ``r >= 0`` (planning units): the
        half-width of the edge-frame rectangle the interior control points stay in; required
        by, and only allowed for, a shape built with ``corridor``.
        """
        sh = self.shape
        n = sh.n_control
        u = np.asarray(u, float)
        v = np.asarray(v, float)
        if init_control_points is None:
            init_control_points = straight_control_points(u, v, n, sh.degree)
        x0 = np.asarray(init_control_points, float).reshape(n, 2)[1:-1].reshape(-1)
        circ, polys = pack_obstacles(obstacles, sh.n_circles, sh.polygons)
        w, bobj = self.objective_parameters(sh.n_samples if n_active is None else int(n_active))
        if sh.obstacle_form == "softmin" and not (gamma and gamma > 0):
            raise ValueError("a softmin obstacle form needs a positive gamma")
        p = [u, v, [kernel.lengthscale, kernel.variance, kernel.noise_variance],
             [beta, gamma if gamma else 1.0],
             np.asarray(test_points, float).reshape(-1, 2).reshape(-1, order="F"),
             test_sqrt_weights(test_points, test_weights), w,
             bobj.reshape(-1, order="F"), circ.reshape(-1, order="F")]
        p += [a.reshape(-1, order="F") for a in polys]
        if sh.n_cond:
            if condition is None:
                condition = conditioning_parameters(kernel, np.zeros((0, 2)), test_points, sh.n_cond,
                                                    test_weights=test_weights)
            p += [np.asarray(a, float).reshape(-1, order="F") for a in condition]
        pvec = np.concatenate([np.ravel(a) for a in p])
        lbx = np.tile([domain.xmin, domain.ymin], n - 2)
        ubx = np.tile([domain.xmax, domain.ymax], n - 2)
        x0 = np.clip(x0, lbx, ubx)
        lbg = np.concatenate([[-np.inf], np.full(self._n_g_obs, clearance)])
        ubg = np.concatenate([[budget * (1.0 - length_rtol)], np.full(self._n_g_obs, np.inf)])
        if sh.corridor != (corridor is not None):
            raise ValueError("a corridor half-width is required by, and only allowed for, a corridor shape")
        if sh.corridor:
            if not corridor >= 0:
                raise ValueError(f"corridor half-width must be >= 0, got {corridor}")
            k, r, duv = n - 2, float(corridor), float(np.linalg.norm(v - u))
            lbg = np.concatenate([lbg, np.full(2 * k, -r)])
            ubg = np.concatenate([ubg, np.full(k, duv + r), np.full(k, r)])
        args = dict(x0=x0, p=pvec, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        warm = warm_start is not None
        if warm:
            lam_x0, lam_g0 = (np.asarray(a, float).reshape(-1) for a in warm_start)
            if lam_x0.shape != x0.shape or lam_g0.shape != lbg.shape:
                raise ValueError(f"warm start multipliers of shapes {lam_x0.shape}, {lam_g0.shape} do not fit "
                                 f"this NLP ({x0.shape}, {lbg.shape})")
            args.update(lam_x0=lam_x0, lam_g0=lam_g0)
        if on_iterate is not None:
            if self.recorder is None:
                raise ValueError("on_iterate needs an NLP built with record_iterates=True")
            self.recorder.sink = lambda z, f: on_iterate(np.vstack([u, np.clip(z, lbx, ubx).reshape(n - 2, 2), v]))
        solver = self._solver_for(warm)
        t0 = time.perf_counter()
        try:
            sol = interrupts.guarded(solver, **args)
        finally:
            if self.recorder is not None:
                self.recorder.sink = None
        dt = time.perf_counter() - t0
        stats = solver.stats()
        z = np.clip(np.asarray(sol["x"]).reshape(-1), lbx, ubx)
        ctrl = np.vstack([u, z.reshape(n - 2, 2), v])
        return SplineSolveResult(
            control_points=ctrl,
            status=str(stats.get("return_status", "unknown")),
            success=bool(stats.get("success", False)),
            iterations=int(stats.get("iter_count", -1)),
            objective=float(sol["f"]),
            solve_time_s=dt,
            lam_x=np.asarray(sol["lam_x"], float).reshape(-1),
            lam_g=np.asarray(sol["lam_g"], float).reshape(-1),
        )

    def dense_polyline(self, control_points: np.ndarray) -> np.ndarray:
        """The output polyline (n_length + 1, 2) of ``control_points`` (n_control, 2); ends
        exact (:func:`~pipeline.planning.bspline.dense_polyline`)."""
        return dense_polyline(control_points, self.shape.degree, self.shape.n_length)


def pack_obstacles(obstacles, n_circle_slots: int, polygon_slots: tuple):
    """Numeric obstacle parameters padded with always-satisfied dummies.

    Returns ``circ`` (n_circle_slots, 3) rows ``(cx, cy, r)`` (dummy: radius
    -1e6) and, per ``(K, slots)`` of ``polygon_slots``, an array (slots, 3 K) of
    rows ``[nx.., ny.., o..]``. A polygon goes in the group of the smallest K
    that holds its k faces; with k < K it repeats its first face: the max is
    unchanged, and ``LSE - log(K) / beta`` still never exceeds it (K terms, each
    <= 1), so the smooth form stays conservative. A dummy slot has zero normals
    and offsets -1 (face distance +1, always satisfied).
    """
    circles = [o for o in obstacles if isinstance(o, Circle)]
    polygons = [o for o in obstacles if isinstance(o, Polygon)]
    if len(circles) + len(polygons) != len(obstacles):
        raise ValueError("obstacles must be Circle or Polygon")
    if len(circles) > n_circle_slots:
        raise ValueError(f"{len(circles)} circles exceed the solver's {n_circle_slots} slots")
    circ = np.zeros((n_circle_slots, 3))
    circ[:, 2] = -1e6
    for i, c in enumerate(circles):
        circ[i] = [c.center[0], c.center[1], c.radius]
    arrays, used = [], [0] * len(polygon_slots)
    for k, slots in polygon_slots:
        a = np.zeros((slots, 3 * k))
        a[:, 2 * k:] = -1.0
        arrays.append(a)
    faces = [k for k, _ in polygon_slots]
    for o in polygons:
        m = len(o.vertices)
        g = next((i for i, k in enumerate(faces) if k >= m and used[i] < polygon_slots[i][1]), None)
        if g is None:
            raise ValueError(f"a {m}-gon does not fit the solver's polygon slots {polygon_slots}")
        arrays[g][used[g]] = polygon_row(o, faces[g])
        used[g] += 1
    return circ, arrays


def polygon_row(polygon: Polygon, n_faces: int) -> np.ndarray:
    """The parameter row (3 n_faces,) ``[nx_1..K, ny_1..K, o_1..K]`` of a convex ``polygon``.

    Unit outward normals and offsets of its k faces (``n . p - o`` is the signed
    face distance, planning units); with ``n_faces = K > k`` the first face is
    repeated (the max over faces is unchanged, see :func:`pack_obstacles`).
    """
    m = len(polygon.vertices)
    if n_faces < m:
        raise ValueError(f"a {m}-gon does not fit {n_faces} faces")
    idx = np.concatenate([np.arange(m), np.zeros(n_faces - m, dtype=int)])
    return np.concatenate([polygon.normals[idx, 0], polygon.normals[idx, 1], polygon.offsets[idx]])


def obstacle_row(obstacle) -> tuple:
    """``(kind, row)`` of one obstacle for :func:`obstacle_piece`: ``("circle", (cx, cy, r))``
    or ``(K, polygon_row(obstacle, K))`` with ``K`` its :func:`face_bucket`."""
    if isinstance(obstacle, Circle):
        return "circle", np.array([obstacle.center[0], obstacle.center[1], obstacle.radius])
    k = face_bucket(len(obstacle.vertices))
    return k, polygon_row(obstacle, k)


def get_spline_nlp(shape: SplineShape, max_iter: int, tol: float,
                   ipopt_options: dict | None = None, cache: SolverCache | None = None,
                   record_iterates: bool = False) -> SplineNLP:
    """The :class:`SplineNLP` for ``(shape, max_iter, tol, ipopt_options, record_iterates)`` from
    ``cache`` (default: the process's :func:`~pipeline.planning.solver_cache.default_cache`),
    built on a miss."""
    key = ("spline", shape, int(max_iter), float(tol), tuple(sorted((ipopt_options or {}).items())),
           bool(record_iterates))
    return (cache or default_cache()).get(
        key, lambda: SplineNLP(shape, max_iter, tol, ipopt_options, record_iterates))


