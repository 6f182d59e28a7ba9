"""End-to-end CLI behaviour: exit codes, one-line errors, no half-written outputs."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from pipeline.cli import main

ROOT = Path(__file__).resolve().parent.parent
SYN = ROOT / "data" / "scenarios" / "synthetic_cluttered.yaml"


def test_plan_and_verify_graph(tmp_path, capsys):
    out = tmp_path / "r.json"
    assert main(["plan", "--scenario", str(SYN), "--method", "graph", "--out", str(out)]) == 0
    route = json.loads(out.read_text())
    assert route["feasible"] and route["method"] == "graph"
    assert route["stages"]["graph"]["optimal"]
    capsys.readouterr()
    assert main(["verify", "--scenario", str(SYN), "--route", str(out)]) == 0
    assert json.loads(capsys.readouterr().out)["ok"]


def test_verify_flags_tampered_route(tmp_path, capsys):
    out = tmp_path / "r.json"
    main(["plan", "--scenario", str(SYN), "--method", "graph", "--out", str(out)])
    route = json.loads(out.read_text())
    route["objective"] -= 1.0
    out.write_text(json.dumps(route))
    capsys.readouterr()
    assert main(["verify", "--scenario", str(SYN), "--route", str(out)]) == 3
    assert json.loads(capsys.readouterr().out)["violations"] == ["objective"]


def _scenario_with(tmp_path, **changes):
    d = yaml.safe_load(SYN.read_text())
    d.update(changes)
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(d))
    return p


@pytest.mark.parametrize("args,needle", [
    (["plan", "--scenario", "missing.yaml", "--method", "graph"], "scenario file not found"),
    (["plan", "--scenario", str(SYN), "--method", "teleport"], "unknown method"),
    (["verify", "--scenario", str(SYN), "--route", "missing.json"], "route file not found"),
])
def test_bad_input_one_clear_error(tmp_path, capsys, args, needle):
    out = tmp_path / "r.json"
    if args[0] == "plan":
        args = args + ["--out", str(out)]
    assert main(args) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0]
    assert not out.exists() and not list(tmp_path.glob(".r.json*"))


def test_start_on_land_and_short_budget(tmp_path, capsys):
    out = tmp_path / "r.json"
    p = _scenario_with(tmp_path, start=[0.7, 1.1])           # centre of a circular obstacle
    assert main(["plan", "--scenario", str(p), "--method", "graph", "--out", str(out)]) == 1
    assert "start" in capsys.readouterr().err
    # longer than the straight line, shorter than any graph path
    p = _scenario_with(tmp_path, budget=1.6)
    assert main(["plan", "--scenario", str(p), "--method", "graph", "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "budget 1.6" in err[0] and f"scenario file {p}, method 'graph'" in err[0]
    assert not out.exists()


def test_malformed_params(tmp_path, capsys):
    bad = tmp_path / "params.yaml"
    bad.write_text("graph: 5\n")
    out = tmp_path / "r.json"
    assert main(["plan", "--scenario", str(SYN), "--method", "graph", "--out", str(out),
                 "--params", str(bad)]) == 1
    assert "graph" in capsys.readouterr().err and not out.exists()
    bad.write_text("graph: {time_limit_s: soon}\n")
    assert main(["plan", "--scenario", str(SYN), "--method", "graph", "--out", str(out),
                 "--params", str(bad)]) == 1
    assert "graph.time_limit_s" in capsys.readouterr().err


def test_module_entry_point(tmp_path):
    out = tmp_path / "r.json"
    proc = subprocess.run([sys.executable, "-m", "pipeline", "plan", "--scenario", str(SYN),
                           "--method", "graph", "--out", str(out)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["feasible"]


def test_ingest_command_line(tmp_path, capsys):
    from pipeline.core.paths import resolve_data_dir

    src = resolve_data_dir() / "seaice" / "NSIDC0081_SEAICE_PS_N25km_20240820_v2.0.nc"
    if not src.is_file():
        pytest.skip("shared data dir not available")
    out = tmp_path / "sic.nc"
    assert main(["ingest", "--input", str(src), "--out", str(out)]) == 0
    import xarray as xr

    with xr.open_dataset(out) as ds:
        (name,) = list(ds.data_vars)[:1]
        v = ds[name].values
        assert set(ds.coords) >= {"lat", "lon"} and 0.0 <= float(np.nanmin(v)) <= float(np.nanmax(v)) <= 1.0
    capsys.readouterr()
    assert main(["ingest", "--input", str(tmp_path / "none.nc"), "--out", str(tmp_path / "x.nc")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and not (tmp_path / "x.nc").exists()
    assert main(["ingest", "--input", str(src), "--variable", "nope", "--out", str(tmp_path / "y.nc")]) == 1
    assert "nope" in capsys.readouterr().err and not (tmp_path / "y.nc").exists()
