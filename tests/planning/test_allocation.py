"""Stage (ii): budget allocation constraints, projection and where the budget goes."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.planning.allocation import allocate_budget, coverage, focal_distances, project_allocation


def _line_edges(n=3, step=1.0):
    xs = np.arange(n + 1) * step
    pts = np.stack([xs, np.zeros_like(xs)], axis=1)
    return pts[:-1], pts[1:]


def test_constraints_hold_exactly_and_cluster_gets_budget():
    u, v = _line_edges(3)
    rng = np.random.default_rng(0)
    # a cluster of test points well off the middle edge, a few elsewhere
    cluster = np.array([1.5, 1.6]) + 0.1 * rng.standard_normal((20, 2))
    others = np.array([[0.5, 0.1], [2.5, -0.1]])
    tests = np.vstack([cluster, others])
    res = allocate_budget(u, v, tests, budget=4.5, r_kernel=0.3, alpha=10.0, max_iter=500)
    assert res.success, res.status
    assert np.sum(res.lengths) <= 4.5
    assert np.all(res.lengths >= res.lower)
    slack = res.lengths - res.lower
    assert np.argmax(slack) == 1
    assert slack[1] > 2 * max(slack[0], slack[2])


def test_no_slack_returns_edge_lengths():
    u, v = _line_edges(2)
    res = allocate_budget(u, v, np.array([[0.5, 0.5]]), budget=2.0, r_kernel=0.3, alpha=10.0, max_iter=50)
    assert res.status == "no_slack"
    np.testing.assert_allclose(res.lengths, [1.0, 1.0])
    assert np.sum(res.lengths) <= 2.0


def test_budget_shorter_than_path_is_an_error():
    u, v = _line_edges(2)
    with pytest.raises(ValueError):
        allocate_budget(u, v, np.zeros((1, 2)), budget=1.5, r_kernel=0.3, alpha=10.0, max_iter=50)


def test_coverage_is_monotone_in_budget():
    u, v = _line_edges(1)
    t = np.array([[0.5, 0.8], [0.5, 2.0]])
    d = focal_distances(u, v, t)
    z1 = coverage(np.array([1.0]), d, 0.2, 10.0)
    z2 = coverage(np.array([2.0]), d, 0.2, 10.0)
    assert np.all(z2 >= z1) and np.all((0 <= z1) & (z1 <= 1))


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.floats(0.01, 5.0), min_size=1, max_size=8),
    st.lists(st.floats(-1.0, 5.0), min_size=8, max_size=8),
    st.floats(0.0, 3.0),
)
def test_projection_is_exactly_feasible(lower, raw, extra):
    lower = np.array(lower)
    budget = float(lower.sum() + extra)
    lengths = lower + np.array(raw[: len(lower)])
    out = project_allocation(lengths, lower, budget)
    assert np.all(out >= lower)
    assert float(np.sum(out)) <= budget
    # feasible input is returned unchanged
    ok = np.maximum(lengths, lower)
    if ok.sum() <= budget:
        np.testing.assert_allclose(out, ok)


def test_cached_solver_serves_other_paths_with_the_same_edge_count():
    """The solver is built once per (edges, test points); a second path reuses it with new data."""
    from pipeline.planning.solver_cache import default_cache

    rng = np.random.default_rng(5)
    tests = rng.uniform(-1, 4, (7, 2))
    u, v = _line_edges(3)
    cache = default_cache()
    cache.clear()
    hits = cache.hits
    first = allocate_budget(u, v, tests, budget=4.5, r_kernel=0.3, alpha=10.0, max_iter=500)
    u2, v2 = u + [0.0, 0.7], v * [1.0, -1.0] + [0.0, 0.7]
    again = allocate_budget(u2, v2, tests, budget=5.0, r_kernel=0.2, alpha=10.0, max_iter=500)
    assert len(cache) == 1 and cache.hits == hits + 1 and again.build_time_s < first.build_time_s
    cache.clear()
    fresh = allocate_budget(u2, v2, tests, budget=5.0, r_kernel=0.2, alpha=10.0, max_iter=500)
    np.testing.assert_array_equal(again.lengths, fresh.lengths)
    # and the coverage it reports is the data's, not the first path's
    assert again.covered == pytest.approx(coverage(again.lengths, focal_distances(u2, v2, tests), 0.2, 10.0).sum())


def test_solver_cache_is_bounded_lru():
    from pipeline.planning.solver_cache import SolverCache

    c = SolverCache(max_entries=2)
    built = []
    for k in ["a", "b", "a", "c", "b"]:
        c.get(k, lambda k=k: built.append(k) or k.upper())
    assert len(c) == 2 and built == ["a", "b", "c", "b"]       # "b" was evicted by "c" (a was fresher)
    assert c.stats() == {"entries": 2, "max_entries": 2, "hits": 1, "misses": 4, "evictions": 2}
    with pytest.raises(ValueError):
        SolverCache(0)


def test_max_stretch_caps_each_edge():
    from pipeline.planning.allocation import allocate_budget

    u = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    v = np.array([[1.0, 0.0], [2.0, 0.0], [3.0, 0.0]])
    tests = np.array([[1.5, 3.0]])                       # far above the middle edge only
    free = allocate_budget(u, v, tests, 9.0, 0.3, alpha=10.0, max_iter=300)
    capped = allocate_budget(u, v, tests, 9.0, 0.3, alpha=10.0, max_iter=300, max_stretch=2.5)
    assert free.lengths[1] > 2.5                         # uncapped, the slack piles on one edge
    assert np.all(capped.lengths <= 2.5 * np.linalg.norm(v - u, axis=1) + 1e-9)
    assert np.all(capped.lengths >= np.linalg.norm(v - u, axis=1) - 1e-12) and capped.lengths.sum() <= 9.0
