import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.core.gp import SEKernel, posterior_covariance, posterior_mean_var, posterior_trace


def naive_posterior(kernel, x, t):
    kxx = kernel(x, x) + kernel.noise_variance * np.eye(len(x))
    return kernel(t, t) - kernel(t, x) @ np.linalg.inv(kxx) @ kernel(x, t)


def test_kernel_formula(rng):
    k = SEKernel(0.7, 2.5, 0.1)
    a, b = rng.normal(size=(4, 2)), rng.normal(size=(3, 2))
    d2 = ((a[:, None, :] - b[None, :, :]) ** 2).sum(-1)
    np.testing.assert_allclose(k(a, b), 2.5 * np.exp(-d2 / (2 * 0.7**2)), rtol=1e-12)


@settings(max_examples=40, deadline=None)
@given(
    n=st.integers(1, 25), m=st.integers(1, 10), seed=st.integers(0, 10_000),
    ls=st.floats(0.1, 3.0), s2=st.floats(0.05, 20.0), noise=st.floats(1e-3, 1.0),
)
def test_trace_and_covariance_match_dense_inverse(n, m, seed, ls, s2, noise):
    rng = np.random.default_rng(seed)
    k = SEKernel(ls, s2, noise)
    x, t = rng.uniform(0, 3, (n, 2)), rng.uniform(0, 3, (m, 2))
    ref = naive_posterior(k, x, t)
    np.testing.assert_allclose(posterior_covariance(k, x, t), ref, atol=1e-8 * s2)
    assert abs(posterior_trace(k, x, t) - np.trace(ref)) <= 1e-8 * s2 * m


def test_no_measurements_gives_prior():
    k = SEKernel(1.0, 3.0, 0.1)
    t = np.zeros((5, 2))
    assert posterior_trace(k, np.zeros((0, 2)), t) == 15.0


def test_posterior_mean_var_against_dense(rng):
    k = SEKernel(0.8, 1.5, 0.05)
    x, g = rng.uniform(0, 3, (15, 2)), rng.uniform(0, 3, (40, 2))
    y = np.sin(x[:, 0]) + 0.3
    mean, var = posterior_mean_var(k, x, y, g, prior_mean=0.3)
    kxx_inv = np.linalg.inv(k(x, x) + k.noise_variance * np.eye(15))
    np.testing.assert_allclose(mean, 0.3 + k(g, x) @ kxx_inv @ (y - 0.3), atol=1e-9)
    np.testing.assert_allclose(var, np.diag(naive_posterior(k, x, g)), atol=1e-9)


def test_more_measurements_never_increase_trace(rng):
    k = SEKernel(0.5, 1.0, 0.1)
    t = rng.uniform(0, 2, (10, 2))
    x = rng.uniform(0, 2, (12, 2))
    traces = [posterior_trace(k, x[:i], t) for i in range(13)]
    assert all(b <= a + 1e-12 for a, b in zip(traces, traces[1:]))


def test_influence_radius():
    k = SEKernel(0.35, 10.0, 0.1)
    r = k.influence_radius(0.1)
    assert np.isclose(k(np.zeros((1, 2)), np.array([[r, 0.0]]))[0, 0], 0.1)


def test_fit_recovers_lengthscale():
    rng = np.random.default_rng(0)
    true = SEKernel(1.0, 0.5, 0.01)
    x = rng.uniform(0, 10, (150, 2))
    cov = true(x, x) + true.noise_variance * np.eye(150)
    y = rng.multivariate_normal(np.zeros(150), cov) + 2.0
    from pipeline.core.gp import fit_hyperparameters

    fitted, info = fit_hyperparameters(x, y, n_restarts=1, seed=0)
    assert 0.6 < fitted.lengthscale < 1.6
    assert info["n_points"] == 150 and abs(info["mean"] - y.mean()) < 1e-12


def test_batched_trace_equals_single():
    from pipeline.core.gp import posterior_trace_batch

    k = SEKernel(0.4, 2.0, 0.05)
    rng = np.random.default_rng(3)
    x, t = rng.uniform(0, 2, (5, 12, 2)), rng.uniform(0, 2, (9, 2))
    np.testing.assert_allclose(posterior_trace_batch(k, x, t), [posterior_trace(k, xi, t) for xi in x], rtol=1e-10)
