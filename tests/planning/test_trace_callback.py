"""The NumPy posterior-trace objective (trace_callback) against the SX pieces and finite differences."""
import casadi as ca
import numpy as np
import pytest

from pipeline.core.gp import SEKernel, posterior_trace
from pipeline.planning.spline_nlp import (CALLBACK_MIN_SAMPLES, conditioned_objective_piece,
                                          conditioning_parameters, objective_form, objective_piece)
from pipeline.planning.trace_callback import trace_value_and_grad

KERN = SEKernel(0.6, 2.0, 0.05)


def _inputs(rng, n_control=7, n_samples=12, n_test=9, n_masked=3):
    ctrl = rng.uniform(0, 3, (n_control, 2))
    tp = rng.uniform(0, 3, (n_test, 2))
    sw = np.sqrt(rng.uniform(0.2, 3.0, n_test))
    w = np.ones(n_samples)
    w[n_samples - n_masked:] = 0.0
    bobj = rng.uniform(0, 1, (n_samples, n_control))
    bobj /= bobj.sum(axis=1, keepdims=True)
    return ctrl, tp, sw, w, bobj


def _value_and_grads(f, args):
    """Value and gradients w.r.t. ctrl and B_obj of piece ``f`` at numeric ``args``."""
    syms = [ca.MX.sym(f"a{i}", *f.sparsity_in(i).shape) for i in range(f.n_in())]
    e = f(*syms)
    fun = ca.Function("vg", syms, [e, ca.gradient(e, syms[0]), ca.gradient(e, syms[5])])
    out = fun(*args)
    return float(out[0]), np.array(out[1]), np.array(out[2])


@pytest.mark.parametrize("conditioned", [False, True])
def test_callback_equals_sx_piece_value_and_gradient(rng, conditioned):
    ctrl, tp, sw, w, bobj = _inputs(rng)
    args = [ctrl, [KERN.lengthscale, KERN.variance, KERN.noise_variance], tp, sw, w, bobj]
    if conditioned:
        others = rng.uniform(0, 3, (6, 2))
        z, p, q, c = conditioning_parameters(KERN, others, tp, 8, test_weights=sw ** 2)
        args += [z, p, q, c]
        pieces = [conditioned_objective_piece(7, 12, 9, 8, form) for form in ("sx", "callback")]
    else:
        pieces = [objective_piece(7, 12, 9, form) for form in ("sx", "callback")]
    (v_sx, gc_sx, gb_sx), (v_cb, gc_cb, gb_cb) = (_value_and_grads(f, args) for f in pieces)
    assert v_cb == pytest.approx(v_sx, rel=1e-10)
    np.testing.assert_allclose(gc_cb, gc_sx, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(gb_cb, gb_sx, rtol=1e-8, atol=1e-10)
    # the masked samples are removed exactly: the value is the GP's own trace of the active ones
    x = bobj[w > 0] @ ctrl
    pts = np.vstack([others, x]) if conditioned else x
    assert v_cb == pytest.approx(posterior_trace(KERN, pts, tp, sw ** 2), rel=1e-9)


def test_gradient_matches_central_differences(rng):
    x = rng.uniform(0, 2, (10, 2))
    tp = rng.uniform(0, 2, (8, 2))
    sw, w = np.sqrt(rng.uniform(0.5, 2, 8)), np.ones(10)
    kern = [0.5, 1.5, 0.02]
    _, g = trace_value_and_grad(x, kern, tp, sw, w)
    h = 1e-6
    num = np.zeros_like(x)
    for idx in np.ndindex(x.shape):
        xp, xm = x.copy(), x.copy()
        xp[idx] += h
        xm[idx] -= h
        num[idx] = (trace_value_and_grad(xp, kern, tp, sw, w, grad=False)[0]
                    - trace_value_and_grad(xm, kern, tp, sw, w, grad=False)[0]) / (2 * h)
    np.testing.assert_allclose(g, num, rtol=1e-5, atol=1e-7)


def test_not_positive_definite_gives_nan():
    x = np.zeros((3, 2))                        # three equal samples and no noise: singular
    value, g = trace_value_and_grad(x, [1.0, 1.0, -0.5], np.ones((2, 2)), np.ones(2), np.ones(3))
    assert np.isnan(value) and np.all(g == 0)


def test_objective_form_rule():
    assert objective_form(CALLBACK_MIN_SAMPLES, "limited-memory") == "callback"
    assert objective_form(CALLBACK_MIN_SAMPLES - 1, "limited-memory") == "sx"
    assert objective_form(10 * CALLBACK_MIN_SAMPLES, "exact") == "sx"     # second derivatives: the SX graph


def test_callback_in_an_nlp_reaches_the_sx_optimum(rng):
    """The same small NLP (move 4 free samples in a box) solved with either objective."""
    tp = rng.uniform(0, 2, (6, 2))
    sw, w = np.ones(6), np.ones(4)
    sols = []
    for form in ("sx", "callback"):
        f = objective_piece(4, 4, 6, form)
        xs = ca.MX.sym("x", 8)
        ctrl = ca.reshape(xs, 2, 4).T
        obj = f(ctrl, ca.DM([0.5, 1.0, 0.05]), ca.DM(tp), ca.DM(sw), ca.DM(w), ca.DM(np.eye(4)))
        solver = ca.nlpsol("s", "ipopt", {"x": xs, "f": obj},
                           {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes",
                            "ipopt.hessian_approximation": "limited-memory", "ipopt.tol": 1e-10})
        sol = solver(x0=np.full(8, 1.0) + 0.1 * np.arange(8), lbx=0.0, ubx=2.0)
        assert solver.stats()["success"]
        sols.append(float(sol["f"]))
    assert sols[1] == pytest.approx(sols[0], rel=1e-6)
