"""The objective at scale: test-point screening and the incremental factorisation give the
numbers of a plain dense solve (to 1e-8 relative, in practice ~1e-14)."""
from __future__ import annotations

import numpy as np
import pytest

from pipeline.core import gp
from pipeline.core.gp import IncrementalTrace, SEKernel, active_test_points, posterior_trace, screening_radius


def dense_reference(kernel, x, t, w=None):
    """sum_j w_j (s2 - k_j^T (K + s_eps^2 I)^-1 k_j) by a plain dense solve (no Cholesky, no screening)."""
    c = kernel(x, x) + kernel.noise_variance * np.eye(len(x))
    kxt = kernel(x, t)
    red = np.sum(kxt * np.linalg.solve(c, kxt), axis=0)
    w = np.ones(len(t)) if w is None else np.asarray(w)
    return float(w @ (kernel.variance - red))


def corridor(rng, n, m, size=40.0):
    """Measurements along a winding route across a large map, test points all over it."""
    s = np.linspace(0, 1, n)
    x = np.column_stack([size * s, size / 2 + 4 * np.sin(6 * s)])
    t = rng.uniform(0, size, (m, 2))
    return x, t


@pytest.mark.parametrize("weighted", [False, True])
def test_screened_trace_matches_dense_reference(weighted):
    rng = np.random.default_rng(1)
    k = SEKernel(0.35, 10.0, 0.1)
    x, t = corridor(rng, 400, 1500)
    w = rng.uniform(0.2, 3.0, len(t)) if weighted else None
    near = active_test_points(k, x, t)
    assert 0.05 < near.mean() < 0.9, "the case must exercise the screening"
    assert x.shape[0] * t.shape[0] >= gp.SCREEN_MIN_ENTRIES
    ref = dense_reference(k, x, t, w)
    assert posterior_trace(k, x, t, w) == pytest.approx(ref, rel=1e-12)


def test_screening_drops_only_negligible_test_points():
    rng = np.random.default_rng(2)
    k = SEKernel(0.5, 2.0, 0.01)
    x, t = corridor(rng, 300, 900)
    r = screening_radius(k, len(x))
    near = active_test_points(k, x, t)
    dmin = np.min(np.linalg.norm(t[:, None] - x[None], axis=2), axis=1)
    np.testing.assert_array_equal(near, dmin <= r)
    far = ~near
    assert far.any()
    # every dropped point's exact reduction is below SCREEN_RTOL * s2
    c = k(x, x) + k.noise_variance * np.eye(len(x))
    kf = k(x, t[far])
    red = np.sum(kf * np.linalg.solve(c, kf), axis=0)
    assert red.max() <= gp.SCREEN_RTOL * k.variance


def test_screening_radius_is_where_the_kernel_falls_below_its_threshold():
    k = SEKernel(0.3, 4.0, 0.2)
    n = 500
    r = screening_radius(k, n)
    delta = np.sqrt(gp.SCREEN_RTOL * k.noise_variance / (n * k.variance))
    val = k(np.zeros((1, 2)), np.array([[r, 0.0]]))[0, 0]
    assert val == pytest.approx(delta * k.variance, rel=1e-9)


@pytest.mark.parametrize("weighted", [False, True])
def test_incremental_trace_push_pop_and_trace_with(weighted):
    rng = np.random.default_rng(3)
    k = SEKernel(0.35, 10.0, 0.1)
    x = rng.uniform(0, 3.5, (120, 2))
    t = rng.uniform(0, 3.5, (70, 2))
    w = rng.uniform(0.5, 2.0, len(t)) if weighted else None
    inc = IncrementalTrace(k, t, w, capacity=4)      # small capacity: the buffers must grow
    assert inc.trace() == pytest.approx((len(t) if w is None else w.sum()) * k.variance)
    blocks = [x[:30], x[30:31], x[31:90], x[90:]]
    for i, b in enumerate(blocks):
        inc.push(b)
        n = sum(len(q) for q in blocks[:i + 1])
        assert inc.n == n
        assert inc.trace() == pytest.approx(dense_reference(k, x[:n], t, w), rel=1e-10)
    # moving the last block: pop it and score candidates on top of the others
    inc.pop()
    moved = blocks[-1] + rng.normal(scale=0.2, size=blocks[-1].shape)
    want = dense_reference(k, np.vstack([x[:90], moved]), t, w)
    assert inc.trace_with(moved) == pytest.approx(want, rel=1e-10)
    assert inc.n == 90                                 # trace_with leaves the stack alone
    assert inc.trace() == pytest.approx(dense_reference(k, x[:90], t, w), rel=1e-10)
    var = inc.variances()
    c = k(x[:90], x[:90]) + k.noise_variance * np.eye(90)
    kxt = k(x[:90], t)
    np.testing.assert_allclose(var, k.variance - np.sum(kxt * np.linalg.solve(c, kxt), axis=0), rtol=1e-9)
    inc.pop().pop().pop()
    with pytest.raises(IndexError):
        inc.pop()


def test_incremental_trace_empty_block_is_a_no_op():
    k = SEKernel(0.35, 10.0, 0.1)
    t = np.array([[0.0, 0.0], [1.0, 1.0]])
    inc = IncrementalTrace(k, t).push(np.array([[0.5, 0.5]]))
    before = inc.trace()
    inc.push(np.zeros((0, 2)))
    assert inc.trace() == before and inc.trace_with(np.zeros((0, 2))) == before
    inc.pop()
    assert inc.trace() == before
