"""The scaling benchmark's pieces: instances varied one size at a time, the exponent fit,
the targets' met / missed logic, the stage's plan list, and the disabled large Arctic case."""
from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.core.geometry import segments_collide
from pipeline.experiments.scaling import (BASE_SIZES, PeakSampler, check_targets, fit_exponent,
                                          obstacles_between_edges, scaled_instance)
from pipeline.stages.benchmark_scaling import _expand_base, scaling_points
from pipeline.stages.params import BenchmarkScalingParams

BASE = dict(n_vertices=11, n_obstacles=12, n_test_points=35, n_measurements=60)


def test_scaled_instance_varies_one_size_and_keeps_the_roadmap_free():
    base = scaled_instance(3, **BASE)
    assert len(base.graph.vertices) == 11 and len(base.obstacles) == 12
    many = scaled_instance(3, **{**BASE, "n_obstacles": 300})
    assert len(many.obstacles) == 300
    np.testing.assert_array_equal(many.graph.vertices, base.graph.vertices)   # the same roadmap
    v, e = many.graph.vertices, many.graph.edges
    assert not segments_collide(many.obstacles, v[e[:, 0]], v[e[:, 1]]).any()
    tp = scaled_instance(3, **{**BASE, "n_test_points": 500})
    assert len(tp.test_points) == 500 and tp.n_measurements == 60
    big = scaled_instance(3, **{**BASE, "n_vertices": 40})
    assert len(big.graph.vertices) == 40 and len(big.graph.edges) >= 39
    again = scaled_instance(3, **{**BASE, "n_obstacles": 300})
    assert [o.signed_distance(np.zeros((1, 2)))[0] for o in again.obstacles] == \
        [o.signed_distance(np.zeros((1, 2)))[0] for o in many.obstacles]          # deterministic


def test_obstacles_between_edges_are_disjoint_and_clear_of_the_edges():
    from pipeline.core.geometry import Domain

    rng = np.random.default_rng(0)
    a, b = np.array([[0.2, 0.2], [0.2, 3.0]]), np.array([[3.3, 3.3], [3.0, 0.5]])
    obs = obstacles_between_edges(rng, 2000, Domain(0, 3.5, 0, 3.5), a, b, scale=math.sqrt(12 / 2000),
                                  clearance=0.02)
    assert len(obs) == 2000
    assert not segments_collide(obs, a, b, 0.0).any()
    pts = np.array([[0.5, 0.5], [1.7, 1.7]])
    assert all((o.signed_distance(pts) > 0).all() for o in obs)   # points on the edges stay free


def test_obstacles_between_edges_keep_the_polygon_vertices_within_the_bound():
    """Past the bound a polygon becomes a circle; below it the same draws give the same shapes."""
    from pipeline.core.geometry import Circle, Domain, Polygon

    a, b = np.array([[0.2, 0.2], [0.2, 3.0]]), np.array([[3.3, 3.3], [3.0, 0.5]])
    kw = dict(scale=math.sqrt(12 / 300), clearance=0.02)
    free = obstacles_between_edges(np.random.default_rng(4), 300, Domain(0, 3.5, 0, 3.5), a, b, **kw)
    n_free = sum(len(o.vertices) for o in free if isinstance(o, Polygon))
    cap = n_free // 2
    capped = obstacles_between_edges(np.random.default_rng(4), 300, Domain(0, 3.5, 0, 3.5), a, b,
                                     max_polygon_vertices=cap, **kw)
    assert len(capped) == 300
    assert sum(len(o.vertices) for o in capped if isinstance(o, Polygon)) <= cap
    assert sum(isinstance(o, Circle) for o in capped) > sum(isinstance(o, Circle) for o in free)
    for o, q in zip(free, capped):            # same centres and sizes, a circle where capped
        if type(o) is type(q) is Polygon:
            np.testing.assert_array_equal(o.vertices, q.vertices)
        elif isinstance(o, Circle):
            assert isinstance(q, Circle) and q.radius == o.radius
    same = obstacles_between_edges(np.random.default_rng(4), 300, Domain(0, 3.5, 0, 3.5), a, b,
                                   max_polygon_vertices=n_free, **kw)
    assert [type(o) for o in same] == [type(o) for o in free]


def test_scaled_instance_stays_within_the_schema_bound_at_5000_obstacles():
    """Seed 1 drew 20,409 polygon vertices before the bound, and the scenario was refused."""
    from pipeline.core.geometry import Polygon
    from pipeline.core.scenario import LIMITS, scenario_from_dict, scenario_to_dict

    sc = scaled_instance(1, **{**BASE, "n_obstacles": 5000})
    assert len(sc.obstacles) == 5000
    assert sum(len(o.vertices) for o in sc.obstacles if isinstance(o, Polygon)) <= LIMITS["total_polygon_vertices"]
    assert len(scenario_from_dict(scenario_to_dict(sc)).obstacles) == 5000


def test_fit_exponent_recovers_a_power_law_with_its_interval():
    rng = np.random.default_rng(1)
    n = np.repeat([10, 30, 100, 300, 1000], 3)
    y = 0.02 * n**1.5 * np.exp(rng.normal(scale=0.05, size=len(n)))
    f = fit_exponent(n, y)
    assert f["exponent"] == pytest.approx(1.5, abs=0.05)
    assert f["ci95"][0] < 1.5 < f["ci95"][1] and f["n"] == 15 and f["n_sizes"] == 5
    assert fit_exponent([10, 10], [1.0, 2.0])["exponent"] is None


def _row(axis, size, **kw):
    r = {"axis": axis, **BASE_SIZES, axis: size, "n_refined": 5, "n_segments": 6, "n_failed": 0, "feasible": True,
         "J": 80.0,
         "J_graph": 100.0, "graph_wall_s": 3.0, "graph_gap": 0.2}
    r.update(kw)
    return r


def test_targets_met_missed_and_not_measured():
    t = BenchmarkScalingParams().targets
    fits = {"obstacles": {"hierarchical_cpu_s": {"exponent": 1.3, "ci95": [1.2, 1.4], "n": 6}},
            "test_points": {"hierarchical_cpu_s": {"exponent": 0.9, "ci95": [0.8, 1.0], "n": 6}}}
    rows = [_row("obstacles", 1000), _row("test_points", 2000, n_refined=4, n_failed=1), _row("vertices", 150)]
    got = {x["target"].split(":")[0]: x["met"] for x in check_targets(rows, fits, t)}
    assert got["obstacles >= 1000"] is True
    assert got["test_points >= 2000"] is False                 # a segment failed
    assert got["vertices >= 150"] is True
    assert got["hierarchical runtime exponent in obstacles <= 1.1 (CPU time of graph, allocation and refinement)"] \
        is False
    assert got["hierarchical runtime exponent in test_points <= 1.2 (CPU time of graph, allocation and refinement)"] \
        is True
    def obstacles_target(rows_):
        return next(x for x in check_targets(rows_, fits, t) if x["target"].startswith("obstacles >= 1000"))

    assert obstacles_target([_row("obstacles", 1000, J=101.0)])["met"] is False     # worse than graph-only
    assert obstacles_target([_row("obstacles", 1000, J=95.0)])["met"] is False      # only 5% below
    # a miss says where and why: the size, its gain, the route returned, what it beat, the polish
    short = obstacles_target([_row("obstacles", 1000), _row("obstacles", 2000, J=100.0, status="graph_fallback",
                                                            selected="graph_full_budget", J_refined=110.0,
                                                            polish_accepted=False,
                                                            polish_failure="Maximum_Iterations_Exceeded, collision")])
    assert short["met"] is False
    assert short["value"].endswith(
        "; short of the goal at obstacles 2000 (0.0%: graph_fallback; the refined route's J 110 lost to the "
        "full-budget graph route's 100; polish not accepted (Maximum_Iterations_Exceeded, collision))")
    assert "short of the goal" not in obstacles_target([_row("obstacles", 1000)])["value"]
    small = obstacles_target([_row("obstacles", 100)])
    assert small["met"] is None and "not measured" in small["value"]


def test_scaling_points_share_the_base_and_expand_to_every_axis():
    pts = scaling_points({"vertices": [11, 25], "obstacles": [12, 100]}, [0, 1])
    assert [p[0] for p in pts].count("base") == 2 and len(pts) == 6
    rows = _expand_base([{"axis": "base", **BASE_SIZES}, {"axis": "vertices", **BASE_SIZES, "vertices": 25}])
    assert sorted(r["axis"] for r in rows) == ["measurements", "obstacles", "test_points", "vertices", "vertices"]


PEAK_SCRIPT = """
import time
import numpy as np
from pipeline.experiments.scaling import PeakSampler


def wait_for_sample(after):          # the sampler thread may be slow to run on a busy machine
    deadline = time.perf_counter() + 30.0
    while not any(s[0] > after for s in mem.samples) and time.perf_counter() < deadline:
        time.sleep(0.01)


with PeakSampler(interval=0.002) as mem:
    t0 = time.perf_counter()
    a = np.ones(40 * 2**20 // 8)            # 40 MiB, touched
    wait_for_sample(time.perf_counter())
    t1 = time.perf_counter()
    del a
    t_freed = time.perf_counter()
    wait_for_sample(t_freed)
peak_alloc, _ = mem.window(t0, t1)
freed = [s[1] for s in mem.samples if s[0] > t_freed]   # samples taken after the array was freed
print(peak_alloc - min(freed))
"""


def test_peak_sampler_sees_a_large_allocation():
    """In a fresh process: a long-lived one (the test session) may serve the array from
    memory it already holds, so its resident size would not move."""
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", PEAK_SCRIPT], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert float(out.stdout.strip().splitlines()[-1]) >= 30.0


def test_arctic_large_disabled_writes_how_to_enable(tmp_path, monkeypatch):
    import json

    from pipeline.stages import STAGES
    from pipeline.stages.arctic_large import run_arctic_large
    from pipeline.stages.params import Params, restrict

    p = Params()
    cfg = p.arctic_large.model_copy(update={"out_dir": str(tmp_path / "out"), "metrics": str(tmp_path / "m.json"),
                                            "enabled": False})
    res = run_arctic_large(restrict(p.model_copy(update={"arctic_large": cfg}), STAGES["arctic_large"][1],
                                    "arctic_large"))
    assert res["enabled"] is False
    m = json.loads((tmp_path / "m.json").read_text())
    assert "dvc exp run -S arctic_large.enabled=true" in m["message"]
    assert (tmp_path / "out" / "disabled.json").is_file()


def test_graph_reference_replaces_a_safeguard_search_that_stopped_early():
    """A safeguard search cut by its limit (a slower machine) is not the graph-only reference:
    the graph method's own, longer search is, when its route is no worse."""
    from pipeline.experiments.scaling import _graph_reference, _reference_note
    from pipeline.planning.params import PlannerParams
    from pipeline.planning.registry import plan

    sc = scaled_instance(0, **BASE)
    params = PlannerParams()
    exact = plan(sc, "graph", params, fallback=False)["objective"]
    cut = {"route": "refined", "objective_graph": exact * 1.3, "search": {"status": "time_limit", "gap": 0.2}}
    got = _graph_reference(sc, params, cut)
    assert got["J_graph"] == pytest.approx(exact) and got["J_graph_status"].startswith("graph method: optimal")
    done = {"objective_graph": exact * 1.3, "search": {"status": "optimal", "gap": 0.0}}
    assert _graph_reference(sc, params, done)["J_graph"] == pytest.approx(exact * 1.3)   # trusted, not re-run
    # the planners' node limit does not cut the reference's search (it stopped at 40,000 nodes on
    # the 30-vertex instance and the reference J_graph rose from 78.0 to 86.4)
    tiny = params.with_overrides({"graph": {"node_limit": 2}})
    assert plan(sc, "graph", tiny, fallback=False)["stages"]["graph"]["status"] == "node_limit"
    got = _graph_reference(sc, tiny, cut)
    assert got["J_graph"] == pytest.approx(exact) and got["J_graph_status"].startswith("graph method: optimal")
    # its own node limit does: the reference stops on a count, whatever the machine's speed
    counted = _graph_reference(sc, params, cut, time_limit_s=600.0, node_limit=2)
    assert counted["J_graph_status"] == "graph method: node_limit" and counted["J_graph"] >= exact
    assert _graph_reference(sc, params, cut, node_limit=10**6)["J_graph"] == pytest.approx(exact)
    reused = _graph_reference(sc, params, {"objective_graph": 5.0, "search": {"status": "reused_graph_stage"}})
    assert reused == {"J_graph": 5.0, "J_graph_status": "optimal (graph stage reused)", "J_graph_gap": 0.0}
    rows = [_row("obstacles", 1000, J_graph_status="time_limit", J_graph_gap=0.2), _row("obstacles", 2000)]
    assert _reference_note(rows) == "; graph-only reference not proven optimal on 1 of 2 (gap up to 20%)"
    assert _reference_note(rows[1:]) == ""


def test_polish_failure_names_the_last_rejected_attempt():
    from pipeline.experiments.scaling import _polish_failure

    rejected = {"rounds": [{"accepted": True, "attempts": [{"status": "Solve_Succeeded"}]},
                           {"accepted": False, "attempts": [{"status": "Maximum_Iterations_Exceeded",
                                                             "reason": "collision"},
                                                            {"status": "Maximum_Iterations_Exceeded",
                                                             "reason": "segment_over_margin"}]}]}
    assert _polish_failure(rejected) == "Maximum_Iterations_Exceeded, segment_over_margin"
    assert _polish_failure({"rounds": rejected["rounds"][:1]}) == ""      # the last round was kept
    assert _polish_failure({**rejected, "accepted": True}) == ""           # an earlier round was kept
    assert _polish_failure({}) == ""
