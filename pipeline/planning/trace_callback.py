"""The posterior-trace objective as NumPy with an analytic gradient, wrapped as CasADi callbacks.

The spline NLPs minimise the (weighted) GP posterior trace at the test points
given samples ``X = B_obj @ ctrl``. As a scalar CasADi graph (SX) that is an
explicit N x N Cholesky of ~N^3/3 nodes, evaluated node by node by CasADi's
virtual machine, and its reverse derivative is twice that: with 60 samples one
gradient costs ~6 ms and is most of an IPOPT iteration. Here the same quantity
is one LAPACK Cholesky (:func:`trace_value_and_grad`), and its gradient comes
from the closed form below, so one evaluation costs ~0.1 ms plus the Python
call. :class:`TraceCallback` makes it a ``casadi.Function`` with the inputs of
the SX pieces (:func:`~pipeline.planning.spline_nlp.objective_piece`,
:func:`~pipeline.planning.spline_nlp.conditioned_objective_piece`), so an NLP
swaps one for the other. The callback gives first derivatives only (for
IPOPT's ``limited-memory`` Hessian); an exact Hessian keeps the SX piece.

Objective (``S`` SPD, ``R`` (N, m), ``sw`` (m,) square roots of the test
weights, ``s2`` the kernel variance, ``c`` the conditioning constant, 0 when
unconditioned)::

    J = s2 sum_j sw_j^2 - c - Tr(R^T S^-1 R)
    S = (w w^T) * K_XX + diag(w s_eps^2 + 1 - w) - K_XZ^w P K_ZX^w
    R = (w sw^T) * K_XT - K_XZ^w Q,          K_XZ^w = diag(w) K_XZ

with mask ``w`` (N,) of zeros and ones (a masked sample is removed exactly) and
``Z, P, Q, c`` from :func:`~pipeline.planning.spline_nlp.conditioning_parameters`
(absent: the plain trace). With ``M = S^-1 R`` the differential is
``dJ = -2 <M, dR> + <M M^T, dS>``, and every kernel entry ``k(a, b) = s2
exp(-|a - b|^2 / 2 l^2)`` has ``dk/da = -k (a - b) / l^2``; so for weight
matrices ``H`` on the kernel entries the gradient row of sample ``i`` is
``-(1/l^2) sum_b H_ib (x_i - b)``. Only ``ctrl`` and ``B_obj`` are
differentiated: the kernel, test points, weights, mask and conditioning are
parameters of every NLP that uses the callback, and their derivative blocks are
declared structurally zero (so CasADi never reads a false value from them).
"""
from __future__ import annotations

import numpy as np
from scipy.linalg import cho_solve, solve_triangular

from ..core.gp import SEKernel

__all__ = ["trace_value_and_grad", "TraceCallback"]


def _pull(h: np.ndarray, x: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``sum_b h_ib (x_i - b)`` (N, 2) for weights ``h`` (N, q) on the kernel entries of ``x`` with ``b`` (q, 2)."""
    return x * h.sum(axis=1, keepdims=True) - h @ b


def trace_value_and_grad(x: np.ndarray, kern, tp: np.ndarray, sw: np.ndarray, w: np.ndarray,
                         cond: tuple | None = None, grad: bool = True) -> tuple[float, np.ndarray | None]:
    """``(J, dJ/dX)``: the weighted posterior trace (module docstring) and its gradient.

    Parameters
    ----------
    x : (N, 2) sample points (planning units).
    kern : (lengthscale, variance, noise_variance).
    tp : (m, 2) test points; sw : (m,) square roots of their weights.
    w : (N,) sample mask of zeros and ones.
    cond : ``(Z (M, 2), P (M, M), Q (M, m), c)`` or None (unconditioned).
    grad : False: the value only (the gradient is returned as None).

    Returns
    -------
    J (variance units) and its gradient (N, 2) with respect to ``x``; NaN and
    zeros when ``S`` is not positive definite (IPOPT then backtracks).
    """
    ell, s2, noise = (float(k) for k in np.ravel(kern)[:3])
    kernel = SEKernel(ell, s2, noise)
    w = np.ravel(w).astype(float)
    sw = np.ravel(sw).astype(float)
    kxx_w = np.outer(w, w) * kernel(x, x)                         # masked K_XX
    kxt_w = np.outer(w, sw) * kernel(x, tp)                       # masked, weighted K_XT
    s_mat = kxx_w + np.diag(w * noise + (1.0 - w))
    r_mat = kxt_w
    c = 0.0
    if cond is not None:
        z, pm, qm, c = cond
        c = float(np.ravel(c)[0])
        kxz_w = w[:, None] * kernel(x, z)                          # K_XZ^w (N, M)
        s_mat = s_mat - kxz_w @ pm @ kxz_w.T
        r_mat = r_mat - kxz_w @ qm
    try:
        low = np.linalg.cholesky(s_mat)
    except np.linalg.LinAlgError:
        return float("nan"), (np.zeros_like(x) if grad else None)
    y = solve_triangular(low, r_mat, lower=True, check_finite=False)
    value = s2 * float(sw @ sw) - c - float(np.sum(y * y))
    if not grad:
        return value, None
    m = cho_solve((low, True), r_mat, check_finite=False)       # S^-1 R (N, m)
    g_s = m @ m.T                                                 # weight on dS
    grad = _pull(-2.0 * m * kxt_w, x, tp) + 2.0 * _pull(g_s * kxx_w, x, x)
    if cond is not None:
        # dR = -dK_XZ^w Q and dS = -dK_XZ^w P K_ZX^w - (.)^T: weight on K_XZ^w
        wz = 2.0 * m @ qm.T - 2.0 * g_s @ kxz_w @ pm
        grad = grad + _pull(wz * kxz_w, x, z)
    return value, -grad / (ell * ell)


def _dense(a) -> np.ndarray:
    """A CasADi DM input as a dense float array of its own shape."""
    return np.array(a, dtype=float)


class TraceCallback:
    """Factory of the ``casadi.Function`` ``(ctrl, kern, T, sw, w, B_obj[, Z, P, Q, c]) -> J``.

    Same inputs, shapes and value as the SX pieces of
    :mod:`pipeline.planning.spline_nlp` (``n_cond`` 0: the plain trace): an MX
    function forms ``X = B_obj @ ctrl`` and calls a ``casadi.Callback`` on ``X``
    that evaluates :func:`trace_value_and_grad`; the callback's reverse derivative
    (any number of adjoint directions) is nonzero for ``X`` only, so CasADi's
    chain rule differentiates ``ctrl`` and ``B_obj``. Build with :meth:`function`;
    the returned Function keeps its callbacks alive (the spline pieces live in the
    process's solver cache).
    """

    @staticmethod
    def function(n_control: int, n_samples: int, n_test: int, n_cond: int = 0):
        """The Function for these sizes (a new object; cache it)."""
        import casadi as ca

        shapes = [(n_samples, 2), (3, 1), (n_test, 2), (n_test, 1), (n_samples, 1)]
        if n_cond:
            shapes += [(n_cond, 2), (n_cond, n_cond), (n_cond, n_test), (1, 1)]
        n_in = len(shapes)

        last = {}

        def evaluate(args):
            """``(J, dJ/dX)`` at ``args``; the last point's pair is kept, since CasADi asks for
            the value and then the adjoint at the same point (one factorisation serves both)."""
            arrays = [_dense(a) for a in args[:n_in]]
            key = b"".join(a.tobytes() for a in arrays)
            if last.get("key") != key:
                x, kern, tp, sw, w = arrays[:5]
                cond = tuple(arrays[5:9]) if n_cond else None
                last["key"], last["out"] = key, trace_value_and_grad(x, kern, tp, sw, w, cond, True)
            return last["out"]

        class _Reverse(ca.Callback):
            """``(inputs, J, seed (1, nadj)) -> adjoints``: nonzero for ``X`` only."""

            def __init__(self, name, nadj, opts=None):
                ca.Callback.__init__(self)
                self.nadj = nadj
                self._zeros = [ca.DM(ca.Sparsity(r, c * nadj), 0.0) for r, c in shapes]
                self.construct(name, opts or {})

            def get_n_in(self):
                return n_in + 2

            def get_n_out(self):
                return n_in

            def get_sparsity_in(self, i):
                if i < n_in:
                    return ca.Sparsity.dense(*shapes[i])
                return ca.Sparsity.dense(1, 1) if i == n_in else ca.Sparsity.dense(1, self.nadj)

            def get_sparsity_out(self, i):
                r, c = shapes[i]
                if i == 0:
                    return ca.Sparsity.dense(r, c * self.nadj)
                return ca.Sparsity(r, c * self.nadj)             # structurally zero: a parameter

            def eval(self, args):
                gx = evaluate(args)[1]
                seed = _dense(args[n_in + 1]).reshape(-1)
                return [ca.DM(np.hstack([s * gx for s in seed]))] + self._zeros[1:]

        class _Trace(ca.Callback):
            def __init__(self, name, opts=None):
                ca.Callback.__init__(self)
                self._reverse = {}
                self.construct(name, opts or {})

            def get_n_in(self):
                return n_in

            def get_n_out(self):
                return 1

            def get_sparsity_in(self, i):
                return ca.Sparsity.dense(*shapes[i])

            def get_sparsity_out(self, i):
                return ca.Sparsity.dense(1, 1)

            def eval(self, args):
                return [ca.DM(evaluate(args)[0])]

            def has_reverse(self, nadj):
                return True

            def get_reverse(self, nadj, name, inames, onames, opts):
                if nadj not in self._reverse:
                    self._reverse[nadj] = _Reverse(name, nadj, opts)
                return self._reverse[nadj]

        tag = f"trace_cb_{n_control}_{n_samples}_{n_test}_{n_cond}"
        core = _Trace(tag + "_x")
        ctrl = ca.MX.sym("ctrl", n_control, 2)
        rest = [ca.MX.sym(f"a{i}", *shapes[i]) for i in range(1, 5)]
        bobj = ca.MX.sym("Bobj", n_samples, n_control)
        extra = [ca.MX.sym(f"c{i}", *shapes[i]) for i in range(5, n_in)]
        fun = ca.Function(tag, [ctrl, *rest, bobj, *extra], [core(ca.mtimes(bobj, ctrl), *rest, *extra)])
        fun._trace_callback = core          # keep the callback (and its reverse) alive with the Function
        return fun
