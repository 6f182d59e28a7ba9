"""Bad inputs of every class end as exit 1 with one line naming the file, key and rule
(never exit 4, never a hang, never a wrong answer); each case reproduces a failure
that used to happen (the exit code it had is in the comment)."""
from __future__ import annotations

import copy
import json
import os
import subprocess
import sys
import threading

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pipeline.cli import main
from pipeline.core.evaluation import verify_route
from pipeline.core.geometry import Polygon
from pipeline.core.io import InputFileError, check_input_file, read_json, write_json
from pipeline.core.routes import RouteError, read_route, write_route
from pipeline.core.scenario import LIMITS, ScenarioError, load_scenario, scenario_from_dict

from tests.conftest import BASE

SETTINGS = dict(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                        HealthCheck.function_scoped_fixture])


def _write(tmp_path, d, name="s.yaml"):
    p = tmp_path / name
    p.write_text(yaml.safe_dump(d))
    return p


def _one_error(capsys):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and "internal error" not in err[0], err
    return err[0]


def _plan(scen, out, *extra):
    return main(["plan", "--scenario", str(scen), "--method", "graph", "--out", str(out), *extra])


# --------------------------------------------------------------------------- non-regular files

def _specials(tmp_path):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    (tmp_path / "dir").mkdir()
    loop = tmp_path / "loop"
    loop.symlink_to(loop)
    return {"/dev/null": "character device", str(fifo): "FIFO", str(tmp_path / "dir"): "directory",
            str(loop): "symlink loop"}


@pytest.mark.parametrize("role", ["scenario", "route", "params"])
def test_fifo_device_directory_symlink_loop_named_not_not_found(tmp_path, capsys, role):
    # before: "not found" for /dev/null, a FIFO and (params) a directory; a symlink loop was exit 4
    scen = _write(tmp_path, copy.deepcopy(BASE))
    assert _plan(scen, tmp_path / "r.json") == 0
    capsys.readouterr()
    for path, kind in _specials(tmp_path).items():
        if role == "scenario":
            code = _plan(path, tmp_path / "o.json")
        elif role == "route":
            code = main(["verify", "--scenario", str(scen), "--route", path])
        else:
            code = _plan(scen, tmp_path / "o.json", "--params", path)
        assert code == 1
        msg = _one_error(capsys)
        assert kind in msg and path in msg and "not found" not in msg
    assert not (tmp_path / "o.json").exists()


def test_fifo_in_meta_land_geojson_does_not_hang(tmp_path):
    # before: plan blocked forever reading the FIFO
    fifo = tmp_path / "land.geojson"
    os.mkfifo(fifo)
    d = copy.deepcopy(BASE)
    d["meta"] = {"land_geojson": str(fifo)}
    scen = _write(tmp_path, d)
    proc = subprocess.run([sys.executable, "-m", "pipeline", "plan", "--scenario", str(scen), "--method", "graph",
                           "--out", str(tmp_path / "r.json")], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1 and "meta.land_geojson" in proc.stderr and "regular file" in proc.stderr


def test_a_fifo_swapped_in_after_the_check_still_cannot_block(tmp_path, monkeypatch):
    import pipeline.core.io as io

    fifo = tmp_path / "f"
    os.mkfifo(fifo)
    monkeypatch.setattr(io, "check_input_file", lambda *a, **k: 0)     # the race: the first check passed
    done = []
    t = threading.Thread(target=lambda: done.append(pytest.raises(InputFileError, io.read_input_bytes, fifo)))
    t.daemon = True
    t.start()
    t.join(20)
    assert done and "FIFO" in str(done[0].value)          # opened non-blocking, refused on its descriptor


def test_file_size_checked_before_reading(tmp_path, capsys):
    from pipeline.core.schema import MAX_YAML_BYTES

    big = tmp_path / "big.yaml"
    with open(big, "wb") as f:                     # sparse: nothing is written or read
        f.truncate(MAX_YAML_BYTES + 1)
    with pytest.raises(InputFileError, match=rf"has {MAX_YAML_BYTES + 1} bytes; at most {MAX_YAML_BYTES}"):
        check_input_file(big, "scenario file", MAX_YAML_BYTES)
    assert _plan(big, tmp_path / "r.json") == 1
    assert f"at most {MAX_YAML_BYTES}" in _one_error(capsys)
    route = tmp_path / "big.json"
    with open(route, "wb") as f:
        f.truncate(65 * 2**20)
    with pytest.raises(RouteError, match="at most 67108864"):
        read_route(route)


# --------------------------------------------------------------------------- strict JSON

def test_route_files_are_strict_json(tmp_path, scenario):
    from pipeline.core.routes import PlanResult, finish_route

    route = finish_route(scenario, "graph", PlanResult(np.vstack([scenario.start, scenario.goal]), "x",
                                                       {"allocation": {"gain": float("nan"), "x": np.inf}}), 0.0)
    p = tmp_path / "r.json"
    write_route(p, route)
    text = p.read_text()
    assert "NaN" not in text and "Infinity" not in text       # before: NaN in stages.allocation
    json.loads(text, parse_constant=lambda c: pytest.fail(f"{c} written"))
    assert read_json(p)["stages"]["allocation"] == {"gain": None, "x": None}
    p.write_text(text.replace('"budget": 8.0', '"budget": Infinity'))
    with pytest.raises(ValueError, match="not valid JSON"):
        read_json(p, strict=True)
    assert read_route(p)["budget"] == float("inf")          # read leniently: the verifier decides
    write_json(tmp_path / "m.json", {"a": [1.0, float("nan")], "b": np.float64("inf")})
    assert json.loads((tmp_path / "m.json").read_text()) == {"a": [1.0, None], "b": None}


# --------------------------------------------------------------------------- numbers, names, meta

@pytest.mark.parametrize("key,value,needle", [
    ("budget", 10**400, "scenario key 'budget' = '<401-digit integer>': must have magnitude <= 1e+12"),
    ("start", [10**400, 0.5], "scenario key 'start': coordinates must have magnitude <= 1e+06"),
    ("test_points", [[0.5, 10**400]], "scenario key 'test_points': coordinates must have magnitude"),
    ("kernel", {"lengthscale": 10**400, "variance": 1.0, "noise_variance": 0.1}, "kernel.lengthscale"),
    ("name", "synthetic\n", "scenario key 'name' = 'synthetic\\n': must be letters"),
    ("name", "ok\nname", "scenario key 'name'"),
])
def test_huge_integers_and_names(tmp_path, capsys, key, value, needle):
    # before: 400-digit integer -> "numerical error: OverflowError ..." with no file or key; the
    # name "synthetic\n" passed (``$`` matches before a trailing newline)
    d = copy.deepcopy(BASE)
    d[key] = value
    scen = _write(tmp_path, d)
    assert _plan(scen, tmp_path / "r.json") == 1
    msg = _one_error(capsys)
    assert str(scen) in msg and needle in msg and "OverflowError" not in msg


def test_huge_integer_graph_edge(tmp_path, capsys):
    d = copy.deepcopy(BASE)
    d["graph"]["edges"][0] = [0, 10**400]
    assert _plan(_write(tmp_path, d), tmp_path / "r.json") == 1
    assert "scenario key 'graph.edges'" in _one_error(capsys)


@pytest.mark.parametrize("meta,needle", [
    ({"land_geojson": 5}, "meta.land_geojson"),                           # before: exit 4
    ({"land_geojson": ["x.geojson"]}, "meta.land_geojson"),               # before: exit 4
    ({"land_geojson": ""}, "meta.land_geojson"),
    ({"land_geojson": "/dev/null"}, "must name a regular file"),          # before: exit 3 (a "land" violation)
    ({"land_geojson_units": "miles"}, "meta.land_geojson_units"),         # before: exit 3
    ({"land_geojson_units": "lonlat"}, "needs the scenario's crs"),
    ({"ice_check": 3}, "meta.ice_check"),
    ({"ice_check": {"raster": "x.nc"}}, "meta.ice_check.limit"),
    ({"ice_check": {"raster": "x.nc", "limit": 7}}, "must be a concentration in [0, 1]"),
    ({"ice_check": {"raster": "x.nc", "limit": 0.5, "limt": 1}}, "did you mean"),
    ({"gp_prior_mean": "high"}, "meta.gp_prior_mean"),
    (["not", "a", "mapping"], "scenario key 'meta'"),
])
def test_malformed_meta_entries(tmp_path, capsys, meta, needle):
    d = copy.deepcopy(BASE)
    d["meta"] = meta
    assert _plan(_write(tmp_path, d), tmp_path / "r.json") == 1
    assert needle in _one_error(capsys)


@pytest.mark.parametrize("crs,scale,needle", [
    ("EPSG:4326", 1e5, "is geographic (degrees)"),                        # before: export exit 4
    ("EPSG:3413", 1e12, "outside the projection's valid coordinates"),    # before: stations at -89.9995
])
def test_crs_times_scale_must_be_valid_coordinates(tmp_path, capsys, crs, scale, needle):
    d = copy.deepcopy(BASE)
    d.update(crs=crs, scale=scale)
    assert _plan(_write(tmp_path, d), tmp_path / "r.json") == 1
    msg = _one_error(capsys)
    assert "scenario key 'scale'" in msg and needle in msg


def test_valid_crs_and_scale_accepted(tmp_path):
    d = copy.deepcopy(BASE)
    d.update(crs="EPSG:3413", scale=1e5)
    d["domain"] = {"xmin": -12.0, "xmax": -8.0, "ymin": -15.0, "ymax": -11.0}
    shift = np.array([-12.0, -15.0])
    for k in ("start", "goal"):
        d[k] = (np.array(d[k]) + shift).tolist()
    d["test_points"] = (np.array(d["test_points"]) + shift).tolist()
    d["graph"]["vertices"] = (np.array(d["graph"]["vertices"]) + shift).tolist()
    for o in d["obstacles"]:
        if o["type"] == "circle":
            o["center"] = (np.array(o["center"]) + shift).tolist()
        else:
            o["vertices"] = (np.array(o["vertices"]) + shift).tolist()
    assert scenario_from_dict(d).scale == 1e5


# --------------------------------------------------------------------------- scale and tolerances

def _scaled(s: float) -> dict:
    """BASE with every length multiplied by ``s`` (lengthscale too: the same problem in other units)."""
    d = copy.deepcopy(BASE)
    d["domain"] = {k: v * s for k, v in d["domain"].items()}
    for o in d["obstacles"]:
        if o["type"] == "circle":
            o["center"] = [c * s for c in o["center"]]
            o["radius"] *= s
        else:
            o["vertices"] = [[x * s, y * s] for x, y in o["vertices"]]
    d["graph"]["vertices"] = [[x * s, y * s] for x, y in d["graph"]["vertices"]]
    d["test_points"] = [[x * s, y * s] for x, y in d["test_points"]]
    d["start"], d["goal"] = [c * s for c in d["start"]], [c * s for c in d["goal"]]
    d["budget"] *= s
    d["kernel"]["lengthscale"] *= s
    return d


def test_tiny_domain_refused_by_the_scale_bound(tmp_path, capsys):
    # before: a 1e-6-wide domain with 1e-7 obstacles: an edge crossing two obstacles was
    # "feasible: true" (contact tolerance 1e-7 as deep as the obstacles) and verify agreed
    d = _scaled(1e-7)                                        # domain 4e-7 wide, the square 1e-7
    d["graph"]["edges"] = [[0, 5]]                           # straight through the square (depth 5e-8)
    assert _plan(_write(tmp_path, d), tmp_path / "r.json") == 1
    msg = _one_error(capsys)
    assert "scenario key 'domain'" in msg and "must lie in [1, 1e+06]" in msg
    assert not (tmp_path / "r.json").exists()


def test_thin_obstacles_refused():
    d = copy.deepcopy(BASE)
    d["obstacles"][1]["radius"] = 5e-5
    with pytest.raises(ScenarioError, match="obstacles\\[1\\].radius.*>= 0.0001"):
        scenario_from_dict(d)
    d = copy.deepcopy(BASE)
    d["obstacles"][0]["vertices"] = [[1.5, 1.5], [2.5, 1.5], [2.5, 1.5001], [1.5, 1.5001]]
    with pytest.raises(ScenarioError, match="polygon is too thin"):
        scenario_from_dict(d)


@settings(**SETTINGS)
@given(st.floats(np.log10(0.25), np.log10(2.4e5)))
def test_verdicts_do_not_depend_on_the_unit_within_the_bound(log_s):
    """Within the scale bound the absolute tolerances are safe: the same problem in other units
    gets the same verdicts (a crossing edge fails, a route along an obstacle's face passes)."""
    s = 10 ** log_s
    sc = scenario_from_dict(_scaled(s))
    from pipeline.core.evaluation import arc_length_samples
    from pipeline.core.gp import posterior_trace

    def verdict(path):
        path = np.asarray(path, float) * s
        meas = arc_length_samples(path, sc.n_measurements)
        route = {"scenario_sha256": __import__("pipeline.core.scenario", fromlist=["x"]).scenario_hash(sc),
                 "path": path.tolist(), "measurements": meas.tolist(),
                 "length": float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum()),
                 "objective": posterior_trace(sc.kernel, meas, sc.test_points)}
        return verify_route(sc, route)["checks"]["obstacles"]["ok"]

    assert not verdict([[0.5, 0.5], [3.5, 3.5]])                       # through the square
    assert verdict([[0.5, 0.5], [1.5, 1.5], [1.5, 3.5], [3.5, 3.5]])   # along its left face: touching
    assert not verdict([[0.5, 0.5], [1.5 + 1e-6, 1.5], [1.5 + 1e-6, 3.5], [3.5, 3.5]])  # 1e-6 inside


# --------------------------------------------------------------------------- bounds that hold

def test_polygon_segment_test_memory_is_linear_in_vertices():
    # before: O(n k^2) memory, about 3.7 GiB for one segment batch near a 1000-gon
    import tracemalloc

    ang = np.linspace(0, 2 * np.pi, LIMITS["polygon_vertices"], endpoint=False)
    poly = Polygon(np.c_[np.cos(ang), np.sin(ang)])
    rng = np.random.default_rng(0)
    a, b = rng.uniform(-2, 2, (2000, 2)), rng.uniform(-2, 2, (2000, 2))
    tracemalloc.start()
    hit = poly.segments_penetrate(a, b)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 200 * 2**20, peak
    # exact: a segment enters the 1000-gon inscribed in the unit circle iff it comes closer to
    # the centre than the inradius cos(pi / 1000) (up to the polygon's corners, left out)
    t = np.clip(-np.einsum("ij,ij->i", a, b - a) / np.einsum("ij,ij->i", b - a, b - a), 0, 1)
    dist = np.linalg.norm(a + t[:, None] * (b - a), axis=1)
    clear = np.abs(dist - np.cos(np.pi / 1000)) > 1e-5
    assert clear.sum() > 1900 and np.array_equal(hit[clear], (dist < np.cos(np.pi / 1000))[clear])


@st.composite
def _convex(draw):
    k = draw(st.integers(3, 40))
    ang = np.sort(np.array(draw(st.lists(st.floats(0, 2 * np.pi - 1e-3), min_size=k, max_size=k, unique=True))))
    r = draw(st.floats(0.2, 3.0))
    return np.c_[r * np.cos(ang), r * np.sin(ang)]


@settings(**SETTINGS)
@given(_convex(), st.lists(st.tuples(*[st.floats(-4, 4)] * 4), min_size=1, max_size=30),
       st.sampled_from([1e-7, 1e-3, -1e-12]))
def test_clip_test_equals_the_brute_force_depth(v, segs, tol):
    import shapely

    hull = shapely.convex_hull(shapely.MultiPoint(v))
    if hull.geom_type != "Polygon" or hull.area < 1e-3:
        return
    v = np.asarray(shapely.orient_polygons(hull).exterior.coords)[:-1]
    if np.linalg.norm(np.roll(v, -1, 0) - v, axis=1).min() < 1e-6:
        return
    poly = Polygon(v)
    s = np.asarray(segs, float)
    a, b = s[:, :2], s[:, 2:]
    got = poly.segments_penetrate(a, b, tol)
    t = np.linspace(0, 1, 2001)[None, :, None]
    pts = a[:, None] + t * (b - a)[:, None]
    depth = -(pts.reshape(-1, 2) @ poly.normals.T - poly.offsets).max(axis=1).reshape(len(a), -1).min(axis=1)
    band = 1e-2 * np.linalg.norm(b - a, axis=1) + 1e-9
    sure = np.abs(depth - tol) > band
    assert np.array_equal(got[sure], (depth > tol)[sure])


# --------------------------------------------------------------------------- command line

def test_verify_into_a_closed_pipe_keeps_exit_3(tmp_path):
    # before: exit 1 ("Broken pipe") instead of 3
    scen = _write(tmp_path, copy.deepcopy(BASE))
    r = tmp_path / "r.json"
    assert _plan(scen, r) == 0
    route = json.loads(r.read_text())
    route["objective"] += 1.0
    r.write_text(json.dumps(route))
    cmd = (f"{sys.executable} -m pipeline verify --scenario {scen} --route {r} | head -1; "
           "exit ${PIPESTATUS[0]}")
    proc = subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, timeout=120,
                          cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    assert proc.returncode == 3, proc.stderr
    assert "Broken pipe" not in proc.stderr and "error" not in proc.stderr


def test_replan_out_dir_checked_before_any_work(tmp_path, capsys, monkeypatch):
    # before: --out-dir '' wrote into the working directory; an unusable --out-dir failed after 38 s
    import pipeline.stages.arctic_replan as ar
    import pipeline.stages.params as sp

    monkeypatch.setattr(ar, "run_replan", lambda *a, **k: pytest.fail("replanned before checking --out-dir"))
    monkeypatch.setattr(sp, "load_params", lambda *a, **k: pytest.fail("read params before checking --out-dir"))
    monkeypatch.chdir(tmp_path)
    scen = _write(tmp_path, copy.deepcopy(BASE))
    f = tmp_path / "file"
    f.write_text("x")
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    cases = [("", "--out-dir is empty"), (str(f), "--out-dir exists and is not a directory"),
             (str(f / "sub"), "--out-dir lies below a file")]
    if os.geteuid() != 0:
        cases.append((str(ro / "sub"), "--out-dir is not writable"))
    before = sorted(os.listdir(tmp_path))
    for d, needle in cases:
        assert main(["replan", "--scenario", str(scen), "--out-dir", d]) == 1
        assert needle in _one_error(capsys)
    assert main(["replan", "--scenario", str(scen), "--out-dir", str(tmp_path / "ok"),
                 "--report-dir", str(f)]) == 1
    assert "--report-dir exists and is not a directory" in _one_error(capsys)
    assert sorted(os.listdir(tmp_path)) == before


# --------------------------------------------------------------------------- deep nesting

@pytest.mark.parametrize("role", ["scenario", "params"])
def test_yaml_nested_past_the_limit_is_one_error_not_a_crash(tmp_path, role):
    # before: 30,000 nested '[' crashed libyaml's composer (SIGSEGV, exit 139, no message)
    from pipeline.core.schema import MAX_YAML_DEPTH

    n = 30 * MAX_YAML_DEPTH
    deep = "[" * n + "]" * n
    scen = _write(tmp_path, copy.deepcopy(BASE))
    if role == "scenario":
        scen.write_text(scen.read_text() + f"meta: {{x: {deep}}}\n")
        extra = []
    else:
        p = tmp_path / "p.yaml"
        p.write_text(f"seed: 0\nx: {deep}\n")
        extra = ["--params", str(p)]
    # a subprocess: a regression would kill the test process itself
    r = subprocess.run([sys.executable, "-m", "pipeline", "plan", "--scenario", str(scen), "--method", "graph",
                        "--out", str(tmp_path / "r.json"), *extra], capture_output=True, text=True, timeout=300)
    err = r.stderr.strip().splitlines()
    assert r.returncode == 1 and len(err) == 1, (r.returncode, r.stderr[-500:])
    assert f"deeper than {MAX_YAML_DEPTH} levels" in err[0] and ("s.yaml" in err[0] or "p.yaml" in err[0])
    assert not (tmp_path / "r.json").exists()


def test_yaml_nested_within_the_limit_still_reads():
    from pipeline.core.schema import MAX_YAML_DEPTH, _parse

    n = MAX_YAML_DEPTH - 1
    v = _parse("x: " + "[" * n + "1" + "]" * n + "\n")["x"]
    for _ in range(n - 1):
        v = v[0]
    assert v == [1]


# --------------------------------------------------------------------------- silent readings

@pytest.mark.parametrize("value", [{}, 0, "none"])
def test_obstacles_that_are_not_a_list_are_an_error_not_no_obstacles(tmp_path, capsys, value):
    # before: 'obstacles: {}' and 'obstacles: 0' planned as if the map had no obstacles (exit 0)
    d = copy.deepcopy(BASE)
    d["obstacles"] = value
    assert _plan(_write(tmp_path, d), tmp_path / "r.json") == 1
    assert "'obstacles'" in _one_error(capsys) and not (tmp_path / "r.json").exists()


@pytest.mark.parametrize("text", ["074", "1_4", "0b111100"])
def test_integers_yaml_1_1_and_1_2_read_differently_are_an_error(tmp_path, capsys, text):
    # before: n_measurements: 074 planned with 60 measurements (YAML 1.1 octal)
    scen = _write(tmp_path, copy.deepcopy(BASE))
    scen.write_text(scen.read_text().replace(f"n_measurements: {BASE['n_measurements']}", f"n_measurements: {text}"))
    assert text in scen.read_text()
    assert _plan(scen, tmp_path / "r.json") == 1
    err = _one_error(capsys)
    assert repr(text) in err and "YAML 1.1 and 1.2" in err and "s.yaml" in err


def test_a_quoted_number_in_the_graph_or_points_is_an_error(tmp_path, capsys):
    # before: an edge ['7', 4] was read as [7, 4]
    d = copy.deepcopy(BASE)
    d["graph"]["edges"][0] = [str(d["graph"]["edges"][0][0]), d["graph"]["edges"][0][1]]
    assert _plan(_write(tmp_path, d), tmp_path / "r.json") == 1
    assert "graph.edges" in _one_error(capsys)
    d = copy.deepcopy(BASE)
    d["test_points"][0] = [str(d["test_points"][0][0]), d["test_points"][0][1]]
    assert _plan(_write(tmp_path, d), tmp_path / "r.json") == 1
    assert "test_points" in _one_error(capsys)


def test_a_departure_beyond_representable_etas_is_a_params_error():
    from pipeline.stages.params import ParamsError, params_from_dict

    with pytest.raises(ParamsError, match="arctic_plan.departure .* between the years 1900 and 2200"):
        params_from_dict({"arctic_plan": {"departure": "9999-12-31T23:00:00Z"}})
    assert params_from_dict({"arctic_plan": {"departure": "2027-07-01T06:00:00Z"}})


def test_a_speed_below_a_ship_under_way_is_a_params_error():
    # before: 1e-9 kn passed (> 0) and export failed with "numerical error: OverflowError: date value
    # out of range (check kernel and coordinate magnitudes)"
    from pipeline.stages.params import ParamsError, params_from_dict

    with pytest.raises(ParamsError, match=r"p.yaml: vessel.speed_knots must be >= 0.5; got 1e-09"):
        params_from_dict({"vessel": {"speed_knots": 1.0e-9}}, "p.yaml")
    assert params_from_dict({"vessel": {"speed_knots": 0.5}}).vessel.speed_knots == 0.5


def test_a_route_json_nested_too_deeply_names_the_file(tmp_path):
    p = tmp_path / "deep.json"
    p.write_text("[" * 100000 + "]" * 100000)
    with pytest.raises(ValueError, match="deep.json nests arrays or objects too deeply"):
        read_json(p, "route file")
