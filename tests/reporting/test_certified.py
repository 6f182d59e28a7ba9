"""The one export path certifies only what it checked; outputs are valid for their format and suffix."""
from __future__ import annotations

import json

import pytest
import yaml

from tests.reporting.helpers import EPSG3413
from pipeline.cli import build_parser, main
from pipeline.core.routes import write_route
from pipeline.reporting.export import FORMATS, format_for_path, route_to_geojson, verify_for_export


def _strict(text):
    def refuse(c):
        raise ValueError(f"non-standard JSON constant {c}")
    return json.loads(text, parse_constant=refuse)


def _one_error(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: "), err
    return err[0]


@pytest.fixture
def files(route_and_scenario, tiny_arctic, tmp_path):
    route, _ = route_and_scenario
    rp = tmp_path / "r.json"
    write_route(rp, route)
    return tiny_arctic, rp


def test_claims_the_verifier_cannot_check_are_not_exported(files, route_and_scenario, tmp_path):
    scen, rp = files
    route, sc = route_and_scenario
    forged = {**json.loads(rp.read_text()), "budget": 999, "method": "hierarchical_certified",
              "status": "optimal", "runtime_s": 0.001}
    rp.write_text(json.dumps(forged))
    for fmt, f in FORMATS.items():
        out = tmp_path / f"x{f.suffix}"
        assert main(["export", "--scenario", str(scen), "--route", str(rp), "--out", str(out)]) == 0
        text = out.read_text()
        assert "hierarchical_certified" not in text and "optimal" not in text, fmt
    props = _strict((tmp_path / "x.geojson").read_text())["features"][0]["properties"]
    assert props["budget"] == sc.budget and "method" not in props and "status" not in props
    assert "runtime_s" not in props and props["feasible"] is True
    assert props["objective"] == pytest.approx(route["objective"], rel=1e-9)
    assert props["length"] == pytest.approx(route["length"], rel=1e-12)
    # a registered method name is kept (provenance), the budget still the scenario's
    assert verify_for_export({**forged, "method": "graph"}, sc).properties["method"] == "graph"


def test_infinite_and_nan_claims_give_strict_json(files, route_and_scenario, tmp_path):
    scen, rp = files
    route = json.loads(rp.read_text())
    route["budget"] = float("inf")
    route["runtime_s"] = float("nan")
    rp.write_text(json.dumps(route))                  # Python writes Infinity / NaN (not JSON)
    assert '"budget": Infinity' in rp.read_text()
    out = tmp_path / "x.geojson"
    assert main(["export", "--scenario", str(scen), "--route", str(rp), "--out", str(out)]) == 0
    props = _strict(out.read_text())["features"][0]["properties"]
    assert props["budget"] == route_and_scenario[1].budget
    _strict(json.dumps(route_to_geojson(route, route_and_scenario[1]), allow_nan=False))
    # a rejected route with a NaN objective: exported on request, still strict JSON
    route["objective"] = float("nan")
    rp.write_text(json.dumps(route))
    assert main(["export", "--scenario", str(scen), "--route", str(rp), "--out", str(out), "--allow-infeasible"]) == 3
    props = _strict(out.read_text())["features"][0]["properties"]
    assert props["feasible"] is False and props["violations"] == ["objective"]
    assert props["objective"] == pytest.approx(route_and_scenario[0]["objective"])   # the recomputed J


@pytest.mark.parametrize("crs,scale,rule", [(EPSG3413, 1e12, "distorts lengths"), ("EPSG:4326", 1e5, "latitude")])
def test_positions_without_valid_lat_lon_are_refused(scenario_dict, tmp_path, capsys, crs, scale, rule):
    scen = tmp_path / "s.yaml"
    scen.write_text(yaml.safe_dump(dict(scenario_dict, crs=crs, scale=scale)))
    rp = tmp_path / "r.json"
    code = main(["plan", "--scenario", str(scen), "--method", "graph", "--out", str(rp)])
    if code == 1:       # the scenario schema refuses a domain x scale outside the CRS's coordinates first
        msg = _one_error(capsys)
        assert "scenario key 'scale'" in msg and not rp.exists(), msg
        return
    assert code == 0
    capsys.readouterr()
    for fmt, f in FORMATS.items():
        out = tmp_path / f"x{f.suffix}"
        assert main(["export", "--scenario", str(scen), "--route", str(rp), "--out", str(out)]) == 1
        msg = _one_error(capsys)
        assert rule in msg and "'scale'" in msg and not out.exists(), (fmt, msg)


def test_format_and_suffix_must_agree(files, tmp_path, capsys):
    scen, rp = files
    out = tmp_path / "x.geojson"
    assert main(["export", "--scenario", str(scen), "--route", str(rp), "--out", str(out), "--format", "gpx"]) == 1
    msg = _one_error(capsys)
    assert "--format gpx" in msg and ".gpx" in msg and str(out) in msg and not out.exists()
    assert main(["export", "--scenario", str(scen), "--route", str(rp), "--out", str(tmp_path / "x.txt")]) == 1
    assert "suffix" in _one_error(capsys)
    # inferred from the suffix (any case) when --format is omitted
    for name, fmt in (("x.rtz", "rtz"), ("X.GPX", "gpx"), ("x.kml", "kml"), ("x.tex", "tex")):
        assert format_for_path(tmp_path / name) == fmt
    out = tmp_path / "x.rtz"
    assert main(["export", "--scenario", str(scen), "--route", str(rp), "--out", str(out)]) == 0
    assert out.read_text().lstrip().startswith("<?xml") and "cirm.org/RTZ/1/2" in out.read_text()


def test_cli_format_choices_are_the_export_formats():
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    export = sub.choices["export"]
    fmt = next(a for a in export._actions if a.dest == "format")
    assert list(fmt.choices) == list(FORMATS)


def test_rejected_route_not_exported_without_flag(files, tmp_path, capsys):
    scen, rp = files
    route = json.loads(rp.read_text())
    route["path"][1] = [route["path"][1][0] + 0.3, route["path"][1][1]]    # moved vertex: length and spacing wrong
    rp.write_text(json.dumps(route))
    for fmt, f in FORMATS.items():
        out = tmp_path / f"x{f.suffix}"
        assert main(["export", "--scenario", str(scen), "--route", str(rp), "--out", str(out)]) == 3
        assert "rejected by the verifier" in _one_error(capsys) and not out.exists()
        assert main(["export", "--scenario", str(scen), "--route", str(rp), "--out", str(out),
                     "--allow-infeasible"]) == 3
        text = out.read_text()
        if fmt == "geojson":
            assert _strict(text)["features"][0]["properties"]["feasible"] is False
        elif fmt != "csv":                        # the schedule CSV has rows only; exit 3 says it
            assert "REJECTED by the verifier" in text, fmt
        capsys.readouterr()


@pytest.mark.parametrize("change", [
    {"measurements": []}, {"path": [[1e308, 1e308], [-11.0, -14.0]]}, {"objective": float("nan")},
    {"path": [[-11.5, -14.5]]}, {"scenario_sha256": "0" * 64}, {"method": ["not", "a", "name"]},
])
def test_odd_rejected_routes_export_cleanly_in_every_format(files, tmp_path, capsys, change):
    """--allow-infeasible on degenerate routes: a valid file stating the verdict (exit 3), or one error
    line (exit 1) when a position has no lon/lat; never a traceback or an internal error."""
    from tests.reporting.helpers import schema

    scen, rp = files
    route = {**json.loads(rp.read_text()), **change}
    rp.write_text(json.dumps(route))
    for fmt, f in FORMATS.items():
        out = tmp_path / f"x{f.suffix}"
        code = main(["export", "--scenario", str(scen), "--route", str(rp), "--out", str(out), "--allow-infeasible"])
        err = capsys.readouterr().err
        assert "Traceback" not in err and "internal error" not in err, err
        if "path" in change and change["path"][0][0] > 1e300:
            assert code == 1 and "no lon/lat" in err and not out.exists()
            continue
        if "method" in change:           # the route is fine; its odd method name is not exported
            assert code == 0, (fmt, err)
            if fmt == "geojson":
                assert "method" not in _strict(out.read_text())["features"][0]["properties"]
            continue
        assert code == 3 and out.stat().st_size > 0, (fmt, err)
        if fmt == "geojson":
            assert _strict(out.read_text())["features"][0]["properties"]["feasible"] is False
        if fmt == "rtz":
            schema("rtz_1_2.xsd").validate(str(out))
        if fmt == "gpx":
            schema("gpx_1_1.xsd").validate(str(out))
