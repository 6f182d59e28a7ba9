"""The obstacle cap of a segment NLP (refinement and joint polish): an edge-frame corridor that prunes safely."""
import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.core.geometry import CONTACT_TOL, Circle, Domain, Polygon, segments_collide
from pipeline.core.gp import SEKernel
from pipeline.core.scenario import Scenario
from pipeline.planning.params import PlannerParams
from pipeline.planning.polish import polish_segments
from pipeline.planning.refinement import (corridor_indices, edge_frame_extent, edge_frame_gaps, prune_indices,
                                         refine_segment)
from pipeline.planning.spline_nlp import SplineShape, get_spline_nlp


def _rectangle(u, v, r) -> shapely.Polygon:
    """The closed rectangle ``[-r, |uv| + r] x [-r, r]`` of the edge frame, in map coordinates."""
    u, v = np.asarray(u, float), np.asarray(v, float)
    e = (v - u) / np.linalg.norm(v - u)
    nrm = np.array([-e[1], e[0]])
    d = float(np.linalg.norm(v - u))
    corners = [u + a * e + b * nrm for a, b in ((-r, -r), (d + r, -r), (d + r, r), (-r, r))]
    return shapely.Polygon(corners)


def _frame_coords(points, u, v):
    u, v = np.asarray(u, float), np.asarray(v, float)
    e = (v - u) / np.linalg.norm(v - u)
    rel = np.asarray(points, float) - u
    return rel @ e, rel @ np.array([-e[1], e[0]])


def _clutter(n, seed, size=3.0):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        c = rng.uniform(0.1, size - 0.1, 2)
        if abs(c[1] - 1.5) < 0.08:                      # keep the edge y = 1.5 free
            continue
        if rng.random() < 0.5:
            out.append(Circle(c, float(rng.uniform(0.02, 0.05))))
        else:
            w = float(rng.uniform(0.03, 0.08))
            th = rng.uniform(0, np.pi)
            rot = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
            sq = np.array([[-w, -w], [w, -w], [w, w], [-w, w]]) / 2 @ rot.T + c
            out.append(Polygon(sq))
    return out


@settings(max_examples=200, deadline=None)
@given(st.floats(-2, 2), st.floats(-2, 2), st.floats(0.05, 1.0), st.floats(0, 2 * np.pi),
       st.floats(0.1, 3.0), st.floats(0, 2 * np.pi), st.booleans(), st.floats(0.0, 0.999))
def test_an_obstacle_misses_every_rectangle_narrower_than_its_gap(cx, cy, size, phi, length, theta, circle, frac):
    u = np.array([0.1, -0.2])
    v = u + length * np.array([np.cos(theta), np.sin(theta)])
    c = np.array([cx, cy])
    if circle:
        o = Circle(c, size)
    else:
        k = np.arange(5)
        o = Polygon(c + size * np.stack([np.cos(phi + 2 * np.pi * k / 5), np.sin(phi + 2 * np.pi * k / 5)], 1))
    gap = float(edge_frame_gaps([o], u, v)[0])
    assert gap >= 0.0
    if gap > 1e-9:
        # any narrower rectangle misses the obstacle (a touch is allowed at exactly the gap)
        assert not _rectangle(u, v, frac * gap).intersects(o.to_shapely().buffer(-1e-9))


def test_few_obstacles_pass_unchanged():
    obs = _clutter(10, 0)
    idx = tuple(range(10))
    assert corridor_indices(obs, idx, np.array([0.0, 1.5]), np.array([3.0, 1.5]), 10) == (idx, None)


@pytest.mark.parametrize("cap", [5, 20, 60])
def test_the_cap_holds_and_dropped_obstacles_miss_the_corridor(cap):
    obs = _clutter(300, 1)
    u, v = np.array([0.2, 1.5]), np.array([2.8, 1.5])
    idx = prune_indices(obs, u, v, 3.4)
    assert len(idx) > cap
    kept, r = corridor_indices(obs, idx, u, v, cap)
    assert r is not None and r > 0
    assert len(kept) <= cap
    assert set(kept) <= set(idx)
    rect = _rectangle(u, v, r)
    for i in set(idx) - set(kept):
        assert not rect.intersects(obs[i].to_shapely()), i
    # the width is the largest with at most cap obstacles: one obstacle more once it widens a little
    assert len(corridor_indices(obs, idx, u, v, cap + 1)[0]) > len(kept)


def _scene(obstacles, budget=3.4):
    rng = np.random.default_rng(3)
    tests = rng.uniform(0.2, 2.8, (20, 2))
    return Scenario(name="clutter", domain=Domain(0.0, 3.0, 0.0, 3.0), obstacles=tuple(obstacles),
                    kernel=SEKernel(0.35, 10.0, 0.1), test_points=tests, start=np.array([0.2, 1.5]),
                    goal=np.array([2.8, 1.5]), budget=budget, n_measurements=30)


def test_nlp_keeps_the_control_points_in_the_corridor():
    sc = _scene([])
    u, v = sc.start, sc.goal
    shape = SplineShape(n_control=6, degree=3, n_samples=8, n_obs=20, n_length=100, n_test=len(sc.test_points),
                        n_circles=0, polygons=(), hessian="limited-memory", length_form="energy",
                        backend="composed", obstacle_form="softmin", corridor=True)
    nlp = get_spline_nlp(shape, 200, 1e-6)
    free = nlp.solve(u, v, 4.0, sc.kernel, sc.test_points, [], sc.domain, clearance=1e-3, beta=80.0,
                     gamma=800.0, length_rtol=1e-7, corridor=10.0)
    r = 0.1
    held = nlp.solve(u, v, 4.0, sc.kernel, sc.test_points, [], sc.domain, clearance=1e-3, beta=80.0,
                     gamma=800.0, length_rtol=1e-7, corridor=r)
    assert free.success and held.success
    t_free, n_free = _frame_coords(free.control_points, u, v)
    assert np.abs(n_free).max() > 2 * r                 # unheld, the curve bends farther out
    t, n = _frame_coords(held.control_points, u, v)
    assert np.all(np.abs(n) <= r + 1e-7)
    assert np.all((t >= -r - 1e-7) & (t <= np.linalg.norm(v - u) + r + 1e-7))
    tc, nc = _frame_coords(nlp.dense_polyline(held.control_points), u, v)
    assert np.all(np.abs(nc) <= r + 1e-7)               # and so does the whole curve
    with pytest.raises(ValueError, match="corridor"):
        nlp.solve(u, v, 4.0, sc.kernel, sc.test_points, [], sc.domain, clearance=1e-3, beta=80.0,
                  gamma=800.0, length_rtol=1e-7)


def test_capped_segment_is_safe_against_every_obstacle():
    obs = _clutter(300, 2)
    sc = _scene(obs)
    base = PlannerParams().refinement.model_copy(update={"max_kept_obstacles": None})
    capped = base.model_copy(update={"max_kept_obstacles": 24})
    seg = refine_segment(0, sc.start, sc.goal, 3.4, sc, 8, capped)
    assert seg.corridor is not None and seg.n_obstacles_kept <= 24
    assert seg.refined, seg.reason
    assert seg.length <= 3.4
    assert not segments_collide(sc.obstacles, seg.polyline[:-1], seg.polyline[1:], CONTACT_TOL).any()
    _, n = _frame_coords(seg.polyline, sc.start, sc.goal)
    assert np.abs(n).max() <= seg.corridor + 1e-7
    # the uncapped segment keeps more obstacles (and carries no corridor)
    full = refine_segment(0, sc.start, sc.goal, 3.4, sc, 8, base)
    assert full.corridor is None and full.n_obstacles_kept > 24


# --------------------------------------------------------------------------- the joint polish


def test_frame_extent_is_the_smallest_rectangle_holding_the_points():
    rng = np.random.default_rng(4)
    u, v = np.array([0.3, 0.2]), np.array([2.1, 1.4])
    pts = u + rng.normal(0.0, 0.6, (30, 2))
    r = edge_frame_extent(pts, u, v)
    t, n = _frame_coords(pts, u, v)
    d = float(np.linalg.norm(v - u))
    assert np.all(np.abs(n) <= r + 1e-12) and np.all((t >= -r - 1e-12) & (t <= d + r + 1e-12))
    # a little narrower and one point falls outside
    q = 0.999 * r
    assert np.any(np.abs(n) > q) or np.any(t < -q) or np.any(t > d + q)
    assert edge_frame_extent(np.vstack([u, v]), u, v) == pytest.approx(0.0, abs=1e-12)


def test_a_minimum_width_widens_the_corridor_and_keeps_what_it_meets():
    obs = _clutter(300, 1)
    u, v = np.array([0.2, 1.5]), np.array([2.8, 1.5])
    idx = prune_indices(obs, u, v, 3.4)
    kept, r = corridor_indices(obs, idx, u, v, 5)
    wide_kept, wide = corridor_indices(obs, idx, u, v, 5, min_width=3 * r)
    assert wide >= 3 * r and len(wide_kept) > len(kept)      # the cap gives way to the width
    rect = _rectangle(u, v, wide)
    for i in set(idx) - set(wide_kept):
        assert not rect.intersects(obs[i].to_shapely()), i
    assert corridor_indices(obs, idx, u, v, 5, min_width=0.5 * r) == (kept, r)


def _polish_round_of(sc, cap):
    params = PlannerParams().with_overrides({"refinement": {"max_kept_obstacles": cap}})
    seg = refine_segment(0, sc.start, sc.goal, 3.1, sc, 8, params.refinement)
    assert seg.refined, seg.reason
    new, info = polish_segments(sc, params, [seg], np.array([sc.start]), np.array([sc.goal]))
    accepted = [r for r in info["rounds"] if r.get("accepted")]
    return seg, new, (accepted[-1] if accepted else info["rounds"][0])     # the round that made ``new``


def test_polish_holds_a_capped_segment_in_its_corridor_and_stays_safe():
    obs = _clutter(300, 2)
    sc = _scene(obs)
    seg, new, rnd = _polish_round_of(sc, 24)
    r = rnd["corridors"][0]
    assert r is not None and r > 0
    rect = _rectangle(sc.start, sc.goal, r + 1e-9)
    dropped = [o for o in obs if rect.intersects(o.to_shapely())]
    assert rnd["obstacles_kept"][0] >= len(dropped)          # every obstacle the corridor meets is kept
    assert new is not None, rnd                             # it also lowers J here
    (s,) = new
    t, n = _frame_coords(s.control_points, sc.start, sc.goal)
    d = float(np.linalg.norm(sc.goal - sc.start))
    assert np.all(np.abs(n) <= r + 1e-7) and np.all((t >= -r - 1e-7) & (t <= d + r + 1e-7))
    assert not segments_collide(sc.obstacles, s.polyline[:-1], s.polyline[1:], CONTACT_TOL).any()
    # uncapped, the polish keeps the ellipse's obstacles and no corridor
    _, _, full = _polish_round_of(sc, None)
    assert full["corridors"] == [None] and full["obstacles_kept"][0] > rnd["obstacles_kept"][0]


def test_a_polish_collision_refines_the_colliding_segments_samples():
    obs = _clutter(300, 2)
    sc = _scene(obs)
    # so few obstacle samples that the first solve's curve passes between them (polish.obs_spacing
    # off: it would raise them, see test_polish_obstacle_samples_follow_the_clutter)
    params = PlannerParams().with_overrides({"refinement": {"max_kept_obstacles": 24, "n_obs": 3},
                                             "polish": {"attempts": 2, "obs_spacing": 0.0}})
    seg = refine_segment(0, sc.start, sc.goal, 3.1, sc, 8,
                         params.refinement.model_copy(update={"n_obs": 40}))
    _, info = polish_segments(sc, params, [seg], np.array([sc.start]), np.array([sc.goal]))
    first, second = info["rounds"][0]["attempts"][:2]
    assert first["reason"] == "collision" and first["colliding_segments"] == [0]
    assert first["n_obs"] == 3 and second["n_obs"] == 3 * params.refinement.retry_obs_factor
    assert second["clearance"] == pytest.approx(first["clearance"] * params.refinement.retry_clearance_factor)


def test_polish_obstacle_samples_follow_the_clutter():
    """``polish.obs_spacing``: in this clutter 3 samples per segment would lie farther apart than
    the obstacles are wide, so the polish starts with more, a doubling of 3, spaced at most half
    the kept obstacles' median width apart (and records them)."""
    obs = _clutter(300, 2)
    sc = _scene(obs)
    params = PlannerParams().with_overrides({"refinement": {"max_kept_obstacles": 24, "n_obs": 3},
                                             "polish": {"attempts": 1, "rounds": 1}})
    seg = refine_segment(0, sc.start, sc.goal, 3.1, sc, 8, params.refinement.model_copy(update={"n_obs": 40}))
    _, info = polish_segments(sc, params, [seg], np.array([sc.start]), np.array([sc.goal]))
    rnd = info["rounds"][0]
    (n,) = rnd["obs_samples"]
    assert n > 3 and n % 3 == 0 and ((n // 3) & (n // 3 - 1)) == 0          # 3 x a power of two
    assert rnd["attempts"][0]["n_obs"] == n
