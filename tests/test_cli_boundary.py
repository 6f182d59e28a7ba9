"""The one error boundary: every failure is one ``error:`` line and a documented exit code."""
import json
import subprocess
import sys

import numpy as np
import pytest
import yaml

from pipeline import cli
from pipeline.cli import main

ARCTIC_CRS = "EPSG:3413"


@pytest.fixture
def scen_file(tmp_path, scenario_dict):
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(scenario_dict))
    return p


def _one_error(capsys):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: "), err
    return err[0]


def _plan(scen, out, method="graph"):
    return main(["plan", "--scenario", str(scen), "--method", method, "--out", str(out)])


def test_out_directory_and_input_checked_before_planning(tmp_path, scen_file, capsys, monkeypatch):
    import pipeline.planning.registry as reg

    monkeypatch.setattr(reg, "plan", lambda *a: pytest.fail("planned before checking --out"))
    assert _plan(scen_file, tmp_path) == 1
    assert "is a directory" in _one_error(capsys)
    assert _plan(scen_file, scen_file) == 1
    assert "overwrite the input" in _one_error(capsys)
    assert yaml.safe_load(scen_file.read_text())["name"] == "tiny"
    assert main(["plan", "--scenario", str(scen_file), "--method", "grahp", "--out", str(tmp_path / "r.json")]) == 1
    assert "did you mean 'graph'" in _one_error(capsys)


@pytest.mark.parametrize("exc,code,needle", [
    (RuntimeError("kaboom"), 4, "internal error: RuntimeError: kaboom; rerun with --debug"),
    (KeyError("timings"), 4, "internal error: KeyError"),
    (KeyboardInterrupt(), 130, "interrupted"),
    (PermissionError(13, "Permission denied", "/x/y"), 1, "Permission denied: /x/y"),
    (OSError(28, "No space left on device", "/x"), 1, "No space left on device"),
    (UnicodeDecodeError("utf-8", b"\xff", 0, 1, "invalid start byte"), 1, "cannot decode"),
    (np.linalg.LinAlgError("not positive definite"), 1, "numerical error"),
    (FloatingPointError("overflow"), 1, "numerical error"),
    (MemoryError(), 1, "out of memory"),
])
def test_every_exception_is_one_line_with_its_code(tmp_path, scen_file, capsys, monkeypatch, exc, code, needle):
    import pipeline.planning.registry as reg

    def boom(*a, **k):
        raise exc

    monkeypatch.setattr(reg, "plan", boom)
    out = tmp_path / "r.json"
    assert _plan(scen_file, out) == code
    assert needle in _one_error(capsys)
    assert not out.exists()


def test_debug_shows_traceback(tmp_path, scen_file, capsys, monkeypatch):
    import pipeline.planning.registry as reg

    monkeypatch.setattr(reg, "plan", lambda *a: 1 / 0)
    assert main(["plan", "--debug", "--scenario", str(scen_file), "--method", "graph",
                 "--out", str(tmp_path / "r.json")]) == 1
    err = capsys.readouterr().err
    assert "Traceback" in err and err.strip().splitlines()[-1].startswith("error: numerical error")


def test_argparse_usage_is_exit_2(capsys):
    with pytest.raises(SystemExit) as e:
        main(["plan"])
    assert e.value.code == 2
    with pytest.raises(SystemExit) as e:
        main(["--help"])
    assert e.value.code == 0 and "exit codes" in capsys.readouterr().out


def test_unknown_stage_and_bad_route(tmp_path, scen_file, capsys):
    assert main(["stage", "nope"]) == 1
    assert "unknown stage" in _one_error(capsys)
    assert main(["stage", "arctic_plna"]) == 1
    assert "did you mean 'arctic_plan'?" in _one_error(capsys)
    r = tmp_path / "r.json"
    r.write_text(json.dumps({"measurements": [], "length": 0, "objective": 0}))
    assert main(["verify", "--scenario", str(scen_file), "--route", str(r)]) == 1
    assert "key 'path': missing" in _one_error(capsys)
    r.write_bytes(b"\xff\xfe")
    assert main(["verify", "--scenario", str(scen_file), "--route", str(r)]) == 1
    assert "not UTF-8" in _one_error(capsys)


def _geo_scenario(tmp_path, scenario_dict, crs=ARCTIC_CRS, name="geo"):
    d = dict(scenario_dict, crs=crs, scale=1e5, name=name)
    p = tmp_path / f"{name}.yaml"
    p.write_text(yaml.safe_dump(d))
    return p


def test_export_verifies_first(tmp_path, scenario_dict, capsys):
    scen = _geo_scenario(tmp_path, scenario_dict)
    r, g = tmp_path / "r.json", tmp_path / "r.geojson"
    assert _plan(scen, r) == 0
    assert main(["export", "--scenario", str(scen), "--route", str(r), "--out", str(g)]) == 0
    props = json.loads(g.read_text())["features"][0]["properties"]
    assert props["feasible"] is True and props["violations"] == []
    # tampered route: refused (exit 3, no file), or exported with the verdict
    route = json.loads(r.read_text())
    route["objective"] -= 1.0
    route["feasible"] = True
    r.write_text(json.dumps(route))
    g.unlink()
    capsys.readouterr()
    assert main(["export", "--scenario", str(scen), "--route", str(r), "--out", str(g)]) == 3
    assert "rejected by the verifier" in _one_error(capsys) and not g.exists()
    assert main(["export", "--scenario", str(scen), "--route", str(r), "--out", str(g),
                 "--allow-infeasible"]) == 3
    props = json.loads(g.read_text())["features"][0]["properties"]
    assert props["feasible"] is False and props["violations"] == ["objective"]


def test_export_other_scenarios_route_refused(tmp_path, scenario_dict, capsys):
    a = _geo_scenario(tmp_path, scenario_dict, name="a")
    b = _geo_scenario(tmp_path, dict(scenario_dict, test_points=[[1.0, 1.0]]), name="b")
    r = tmp_path / "r.json"
    assert _plan(a, r) == 0
    capsys.readouterr()
    assert main(["export", "--scenario", str(b), "--route", str(r), "--out", str(tmp_path / "x.geojson")]) == 3
    assert "scenario" in _one_error(capsys)


def test_invalid_crs_is_one_error(tmp_path, scenario_dict, capsys):
    scen = _geo_scenario(tmp_path, scenario_dict, crs="+proj=nonsense")
    assert main(["export", "--scenario", str(scen), "--route", str(tmp_path / "r.json"),
                 "--out", str(tmp_path / "x.geojson")]) == 1
    assert "'crs'" in _one_error(capsys)


def test_stage_errors_go_through_the_boundary(tmp_path, capsys, monkeypatch):
    import pipeline.stages as st

    monkeypatch.setattr(st, "run_stage", lambda name, params, **kw: (_ for _ in ()).throw(ValueError("bad thing")))
    assert main(["stage", "benchmark_synthetic"]) == 4
    assert "internal error: ValueError: bad thing" in _one_error(capsys)


def test_subprocess_no_traceback(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_bytes(b"\x80\x81 not utf8")
    proc = subprocess.run([sys.executable, "-m", "pipeline", "plan", "--scenario", str(p), "--method",
                           "graph", "--out", str(tmp_path / "r.json")], capture_output=True, text=True)
    assert proc.returncode == 1 and "Traceback" not in proc.stderr
    assert proc.stderr.strip().startswith("error: scenario file") and "UTF-8" in proc.stderr


@pytest.mark.parametrize("change", [
    {"measurements": []}, {"path": [[1e308, 1e308], [0.5, 0.5]]}, {"objective": float("nan")},
    {"path": [[0.5, 0.5]]}, {"scenario_sha256": "0" * 64},
])
def test_export_allow_infeasible_odd_routes(tmp_path, scenario_dict, capsys, change):
    scen = _geo_scenario(tmp_path, scenario_dict)
    r, g = tmp_path / "r.json", tmp_path / "r.geojson"
    assert _plan(scen, r) == 0
    route = json.loads(r.read_text())
    route.update(change)
    r.write_text(json.dumps(route))
    capsys.readouterr()
    assert main(["verify", "--scenario", str(scen), "--route", str(r)]) == 3
    code = main(["export", "--scenario", str(scen), "--route", str(r), "--out", str(g), "--allow-infeasible"])
    err = capsys.readouterr().err
    assert "Traceback" not in err and "Warning" not in err
    if "path" in change and change["path"][0][0] > 1e300:     # no lon/lat for such points: bad input
        assert code == 1 and "no lon/lat" in err and not g.exists()
    else:
        assert code == 3 and json.loads(g.read_text())["features"][0]["properties"]["feasible"] is False


def test_export_with_a_tiny_speed_names_the_params_key(tmp_path, scenario_dict, capsys):
    # before: "error: numerical error: OverflowError: date value out of range (check kernel and
    # coordinate magnitudes)" after the verification
    scen = _geo_scenario(tmp_path, scenario_dict)
    r, params = tmp_path / "r.json", tmp_path / "p.yaml"
    assert _plan(scen, r) == 0
    params.write_text("vessel: {speed_knots: 1.0e-9}\n")
    capsys.readouterr()
    assert main(["export", "--scenario", str(scen), "--route", str(r), "--params", str(params),
                 "--out", str(tmp_path / "r.rtz")]) == 1
    assert _one_error(capsys) == f"error: {params}: vessel.speed_knots must be >= 0.5; got 1e-09"
    assert not (tmp_path / "r.rtz").exists()


def test_device_output_refused(tmp_path, scen_file, capsys):
    assert _plan(scen_file, "/dev/null") == 1
    assert "not a regular file" in _one_error(capsys)


def test_plan_and_export_write_through_a_symlink_out(tmp_path, scenario_dict, capsys):
    # before: exit 0, the link became a regular file and its target was left as it was
    # (`plan --out /dev/stdout` replaced the system link)
    scen = _geo_scenario(tmp_path, scenario_dict)
    (tmp_path / "real").mkdir()
    for name in ("r.json", "r.gpx"):
        (tmp_path / "real" / name).write_text("old")
        (tmp_path / name).symlink_to(tmp_path / "real" / name)
    assert _plan(scen, tmp_path / "r.json") == 0
    assert main(["export", "--scenario", str(scen), "--route", str(tmp_path / "r.json"),
                 "--out", str(tmp_path / "r.gpx")]) == 0
    for name in ("r.json", "r.gpx"):
        assert (tmp_path / name).is_symlink() and (tmp_path / "real" / name).read_text() != "old"
    assert json.loads((tmp_path / "real" / "r.json").read_text())["feasible"] is True
    assert sorted(p.name for p in (tmp_path / "real").iterdir()) == ["r.gpx", "r.json"]
    fifo = tmp_path / "pipe"
    import os

    os.mkfifo(fifo)
    (tmp_path / "p.json").symlink_to(fifo)
    capsys.readouterr()
    assert _plan(scen, tmp_path / "p.json") == 1
    err = _one_error(capsys)
    assert "--out exists and is a FIFO" in err and "p.json" in err and (tmp_path / "p.json").is_symlink()


def test_an_uncreatable_out_directory_is_refused_before_planning(scen_file, capsys, monkeypatch, uncreatable_dir):
    # before: the check passed, the route was planned and the write failed naming the temporary file
    import pipeline.planning.registry as reg

    monkeypatch.setattr(reg, "plan", lambda *a: pytest.fail("planned before probing --out"))
    out = uncreatable_dir / "r.json"
    assert _plan(scen_file, out) == 1
    err = _one_error(capsys)
    assert err.startswith("error: --out: no file can be created in") and err.endswith(f": {out}")


def test_a_write_that_fails_names_out_and_the_users_path(tmp_path, scen_file):
    # a file-size limit (root cannot write past it either) makes the route's write fail after planning;
    # before: "error: File too large", naming neither the option nor the file
    import resource

    out = tmp_path / "r.json"
    proc = subprocess.run([sys.executable, "-m", "pipeline", "plan", "--scenario", str(scen_file), "--method",
                           "graph", "--out", str(out)], capture_output=True, text=True,
                          preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (200, resource.RLIM_INFINITY)))
    assert proc.returncode == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert proc.stderr.strip() == f"error: cannot write --out (File too large): {out}"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.yaml"]


def test_sigterm_is_an_interrupt_exit_130_and_no_output(tmp_path, scen_file):
    import signal
    import time

    params = tmp_path / "params.yaml"
    params.write_text("cmaes: {max_iter: 10000000, time_limit_s: 60.0}\n")
    out = tmp_path / "r.json"
    proc = subprocess.Popen([sys.executable, "-m", "pipeline", "plan", "--scenario", str(scen_file),
                             "--method", "cmaes", "--params", str(params), "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(4.0)                      # imported and planning
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1] == "error: interrupted"
    assert not out.exists()
