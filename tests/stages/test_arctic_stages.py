"""Arctic stages end to end on the shared data (small GP subsample), frame round trips, errors."""
from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
import xarray as xr

from pipeline.arctic import fields, frame as frame_mod, params as arctic_params_mod
from pipeline.stages import arctic as arctic_stages
from pipeline.stages.params import ParamsError, params_from_dict
from pipeline.core.paths import resolve_data_dir
from pipeline.core.scenario import load_scenario
from pipeline.core.geometry import segments_collide

DATA = resolve_data_dir()
needs_data = pytest.mark.skipif(not (DATA / "seaice").is_dir() or not (DATA / "cartopy").is_dir(),
                                reason="shared data dir not available")


#: one case of the chain, the summer field (the tests run the chain once, not three times)
CASES = {"summer": {"label": "summer", "ingest": {"source": "preset", "preset": "nsidc0081_2024-08-20"}}}


def _params(tmp_path, **over):
    a = {"out_dir": str(tmp_path / "arctic"), "metrics_dir": str(tmp_path / "metrics"),
         "gp": {"n_points": 80, "n_restarts": 0}, "cases": CASES}
    for k, v in over.items():
        a[k] = {**a.get(k, {}), **v} if isinstance(v, dict) and k != "cases" else v
    return params_from_dict({"arctic": a, "arctic_plan": {"baseline_case": "summer"},
                             "arctic_sweep": {"case": "summer"}, "arctic_summary": {"target_case": "summer"}})


@pytest.fixture(scope="module")
def chain(tmp_path_factory):
    if not (DATA / "seaice").is_dir():
        pytest.skip("shared data dir not available")
    tmp = tmp_path_factory.mktemp("arctic")
    p = _params(tmp)
    times = arctic_stages.run_all(p)
    return tmp, p, times


def _scenario(tmp, setting="paper"):
    return load_scenario(tmp / "arctic" / "cases" / "summer" / "scenarios" / f"{setting}.yaml")


def test_frame_round_trip():
    f = frame_mod.build_frame(arctic_params_mod.FrameParams())
    lon = np.array([-80.0, -124.0, -100.0]); lat = np.array([74.3, 70.8, 72.0])
    x, y = f.to_plan(lon, lat)
    lo, la = f.to_lonlat(x, y)
    np.testing.assert_allclose(lo, lon, atol=1e-9); np.testing.assert_allclose(la, lat, atol=1e-9)
    x0, y0, x1, y1 = f.rect
    assert np.all((x > x0 + 1) & (x < x1 - 1) & (y > y0 + 1) & (y < y1 - 1))   # start/goal well inside
    assert "stere" in f.proj4() and f.scale == 1e5
    g = frame_mod.PlanningFrame.from_dict(json.loads(json.dumps(f.as_dict())))
    assert g == f
    f3411 = frame_mod.build_frame(arctic_params_mod.FrameParams(crs="EPSG:3411"))
    np.testing.assert_allclose(f3411.to_plan(lon, lat), (x, y), atol=0.01)   # ~1 km: same projection, other ellipsoid


def test_params_validation():
    with pytest.raises(ParamsError, match="arctic.roadmap: unknown key 'n_vertex'; did you mean 'n_vertices'"):
        params_from_dict({"arctic": {"roadmap": {"n_vertex": 3}}})
    with pytest.raises(arctic_params_mod.ArcticError, match="projected"):
        frame_mod.build_frame(arctic_params_mod.FrameParams(crs="EPSG:4326"))
    with pytest.raises(ParamsError, match=r"arctic.cases.summer.ingest.preset must be one of"):
        params_from_dict({"arctic": {"cases": {"summer": {"label": "x", "ingest": {"preset": "nope"}}}},
                          "arctic_plan": {"baseline_case": "summer"}, "arctic_sweep": {"case": "summer"},
                          "arctic_summary": {"target_case": "summer"}, "arctic_ice": {"case": "summer"}})


@needs_data
def test_chain_outputs(chain):
    tmp, p, times = chain
    sc = _scenario(tmp)                                              # validates graph collision-freeness
    assert sc.scale == 1e5 and "stere" in sc.crs
    assert 25 <= len(sc.graph.vertices) <= 45
    v, e = sc.graph.vertices, sc.graph.edges
    assert not segments_collide(sc.obstacles, v[e[:, 0]], v[e[:, 1]]).any()
    np.testing.assert_allclose(sc.start, v[0]); np.testing.assert_allclose(sc.goal, v[1])
    assert len(sc.test_points) == 30 and sc.n_measurements == 60
    for pt in sc.test_points:
        assert all(o.signed_distance(pt)[0] >= 0 for o in sc.obstacles)
    obs = json.loads((tmp / "metrics" / "obstacles.json").read_text())
    assert obs["piece_count"] == len(sc.obstacles) and 100 <= obs["piece_count"] <= 450
    assert obs["union_rel_area_difference"] <= 1e-9 and obs["true_land_uncovered_area"] <= 1e-9 * obs["true_land_area"]
    rmm = json.loads((tmp / "metrics" / "roadmap.json").read_text())
    assert sc.budget == pytest.approx(1.5 * rmm["shortest_path_length"])
    gp = json.loads((tmp / "metrics" / "gp" / "summer.json").read_text())
    assert gp["n_points"] == 80 and gp["paper"]["lengthscale"] == 1.8
    assert sc.kernel.lengthscale == pytest.approx(gp["lengthscale"])
    gj = json.loads((tmp / "arctic" / "obstacles.geojson").read_text())
    assert len(gj["features"]) == len(sc.obstacles)
    truth = xr.open_dataset(tmp / "arctic" / "cases" / "summer" / "truth.nc")
    s = truth["sic"].values
    assert np.all(np.isfinite(s[truth["water"].values == 1])) and np.nanmax(s) <= 1 and np.nanmin(s) >= 0
    imp = xr.open_dataset(tmp / "arctic" / "importance.nc")
    dens = imp["density"].values
    assert np.nansum(dens) * (0.25 ** 2) == pytest.approx(1.0, rel=1e-5)
    assert sc.meta["truth_field"].endswith("truth.nc") and sc.meta["piece_count"] == len(sc.obstacles)
    # the map setting: underway sampling, the weighted variance at the quadrature nodes
    und = _scenario(tmp, "underway")
    assert und.measurement_spacing == 0.25 and und.test_weights is not None
    assert und.test_weights.mean() == pytest.approx(1.0) and len(und.test_points) <= 150
    assert und.n_measurements == int(np.floor(und.budget / 0.25)) + 1


@needs_data
def test_start_on_land_is_clear_error(chain):
    tmp, p, _ = chain
    bad = _params(tmp, roadmap={"start": [75.0, -100.0]})            # Bathurst Island
    with pytest.raises(arctic_params_mod.ArcticError, match="start .* lies on land"):
        arctic_stages.run_roadmap(bad)
    bad = _params(tmp, roadmap={"goal": [72.0, -110.0]})             # Victoria Island
    with pytest.raises(arctic_params_mod.ArcticError, match="goal .* lies on land"):
        arctic_stages.run_roadmap(bad)


@needs_data
def test_all_masked_region_is_clear_error(chain):
    tmp, p, _ = chain
    ap = p.arctic
    frame, pieces = arctic_stages.load_frame(ap), arctic_stages.load_pieces(ap)
    lat, lon = np.meshgrid(np.linspace(60, 85, 40), np.linspace(-140, -50, 50), indexing="ij")
    field = xr.Dataset({"sic": (("y", "x"), np.full(lat.shape, np.nan, np.float32))},
                       coords={"lat": (("y", "x"), lat), "lon": (("y", "x"), lon)})
    with pytest.raises(arctic_params_mod.ArcticError, match="all masked|no valid"):
        fields.build_gp_fit(field, frame, pieces, 50, 0, 0)
    with pytest.raises(arctic_params_mod.ArcticError, match="no valid"):
        fields.build_truth(field, frame, pieces)


@needs_data
def test_a_bad_setting_leaves_every_scenario_of_the_case_as_it_was(chain):
    # before: paper.yaml was replaced, then the underway setting failed (too many measurements)
    from pipeline.core.errors import PipelineError

    tmp, p, _ = chain
    sdir = tmp / "arctic" / "cases" / "summer" / "scenarios"
    before = {f.name: f.read_bytes() for f in sdir.iterdir()}
    metrics = sorted((tmp / "metrics").rglob("*scenarios*"))
    old_metrics = {f: f.read_bytes() for f in metrics if f.is_file()}
    settings = {"paper": {"n_measurements": 30, "measurement_spacing": None, "objective": "trace"},
                "underway": {"n_measurements": None, "measurement_spacing": 0.001,
                             "objective": "weighted_variance"}}
    with pytest.raises(PipelineError, match="measurement"):
        arctic_stages.run_scenario(_params(tmp, settings=settings), "summer")
    assert {f.name: f.read_bytes() for f in sdir.iterdir()} == before
    assert {f: f.read_bytes() for f in old_metrics} == old_metrics


@needs_data
def test_importance_raster_and_missing_inputs(chain, tmp_path):
    tmp, p, _ = chain
    lat, lon = np.linspace(65, 82, 30), np.linspace(-135, -55, 40)
    val = np.exp(-((lon[None, :] + 100) ** 2) / 50.0) * np.ones((30, 1))
    r = tmp_path / "imp.nc"
    xr.Dataset({"I": (("lat", "lon"), val)}, coords={"lat": lat, "lon": lon}).to_netcdf(r)
    q = _params(tmp, importance={"raster": str(r)})
    arctic_stages.run_importance(q)
    pts = np.array(json.loads((tmp / "arctic" / "test_points.json").read_text())["latlon"])
    assert np.median(np.abs(pts[:, 1] + 100)) < 8                   # drawn where the raster is large
    arctic_stages.run_importance(p)                                         # restore defaults for other tests
    with pytest.raises(arctic_params_mod.ArcticError, match="not found"):
        arctic_stages.run_roadmap(_params(tmp_path / "empty"))


@needs_data
def test_arctic_plan_stage_writes_verified_routes(chain):
    from pipeline.core.evaluation import verify_route
    from pipeline.core.routes import read_route
    from pipeline.stages.arctic_plan import run_arctic_plan

    tmp, p, _ = chain
    d = p.model_dump()
    d["arctic"]["settings"] = {"paper": d["arctic"]["settings"]["paper"]}
    d.update(data_dir=str(tmp / "no_data"), arctic_plan={
        "methods": ["graph", "hierarchical"], "baselines": [], "baseline_case": "summer", "budgets": [30],
        "n_cruises": 3, "n_boot": 100, "n_jobs": 1, "out_dir": str(tmp / "plan"), "report_dir": str(tmp / "rep"),
        "metrics_dir": str(tmp / "metrics" / "plans")})
    params = params_from_dict(d)
    sc = _scenario(tmp)
    assert sc.meta["land_geojson"].endswith("land.geojson")          # the verifier checks the true coastline
    result = run_arctic_plan(params, "summer")
    res = result["settings"]["paper"]["plans"]["30"]
    for m in ("graph", "hierarchical"):
        route = read_route(tmp / "plan" / "summer" / "routes" / f"{sc.name}_B30__{m}.json")
        # each budget's scenario is written beside the routes, so a user can re-check them
        sc_b = load_scenario(tmp / "plan" / "summer" / "scenarios" / f"{sc.name}_B30.yaml")
        assert sc_b.budget == 30.0
        rep = verify_route(sc_b, route)
        assert rep["ok"] and "land" in rep["checks"] and res[m]["feasible"]
        gj = json.loads((tmp / "plan" / "summer" / "routes" / f"{sc.name}_B30__{m}.geojson").read_text())
        lon, lat = np.array(gj["features"][0]["geometry"]["coordinates"])[[0, -1]].T
        np.testing.assert_allclose(lat, [74.3, 70.8], atol=0.3)          # Lancaster Sound -> Amundsen Gulf
        c = res[m]["cruises"]
        assert 0 <= c["rmse_test_points"] < 1 and 0 <= c["weighted_rmse"] < 1
    assert res["hierarchical"]["objective"] <= res["graph"]["objective"] * 1.05
    for ext in ("csv", "md", "tex"):
        assert (tmp / "rep" / "summer" / f"estimation.{ext}").stat().st_size > 0
    for ext in ("pdf", "png"):
        assert (tmp / "rep" / "summer" / "figures" / f"plan_paper_B30_graph.{ext}").stat().st_size > 10_000


def test_era5_stage_manifest_and_missing_credentials(tmp_path, monkeypatch):
    from pipeline.arctic.era5 import Era5Error

    monkeypatch.delenv("CDSAPI_URL", raising=False)
    monkeypatch.delenv("CDSAPI_KEY", raising=False)
    monkeypatch.setenv("HOME", str(tmp_path))                       # no ~/.cdsapirc
    p = _params(tmp_path, era5={"download_dir": str(tmp_path / "era5")})
    arctic_stages.run_era5(p)
    man = json.loads((tmp_path / "era5" / "requests.json").read_text())
    assert not man["selected"] and man["downloaded"] == []
    req = man["requests"][0]["request"]
    assert req["variable"] == ["sea_ice_cover"] and req["data_format"] == "netcdf"
    n, w, s, e = req["area"]
    assert n > s and w < e
    sel = _params(tmp_path, era5={"download_dir": str(tmp_path / "era5b")},
                  cases={"summer": {"label": "summer", "ingest": {"source": "era5"}}})
    with pytest.raises(Era5Error, match="credentials"):
        arctic_stages.run_era5(sel)
    assert not (tmp_path / "era5b" / "requests.json").exists()


def test_data_dir_precedence(monkeypatch, tmp_path):
    from pipeline.core.paths import PROJECT_ROOT
    from pipeline.stages.params import data_dir

    monkeypatch.delenv("PIPELINE_DATA_DIR", raising=False)
    assert data_dir(params_from_dict({})) == PROJECT_ROOT.parent / "shared" / "data"
    monkeypatch.setenv("PIPELINE_DATA_DIR", str(tmp_path / "env"))
    assert data_dir(params_from_dict({})) == tmp_path / "env"
    assert data_dir(params_from_dict({"data_dir": str(tmp_path / "top")})) == tmp_path / "top"
    both = {"data_dir": str(tmp_path / "top"), "arctic": {"data_dir": str(tmp_path / "arc")}}
    assert data_dir(params_from_dict(both)) == tmp_path / "arc"


def test_a_grid_spacing_too_fine_for_memory_is_a_clear_error():
    # before: grid_spacing 0.002 built a 131-million-cell grid; arctic_truth then took 8.4 GB
    from pipeline.arctic.frame import MAX_GRID_CELLS, build_frame

    with pytest.raises(arctic_params_mod.ArcticError, match=r"grid_spacing 0.002 .* cells .* at most"):
        build_frame(arctic_params_mod.FrameParams(grid_spacing=0.002))
    xs, ys = build_frame(arctic_params_mod.FrameParams()).grid()
    assert len(xs) * len(ys) < MAX_GRID_CELLS


def test_a_start_or_goal_outside_the_region_says_so():
    # before: a goal north of lat_max was reported as "not connected through water"
    from pipeline.arctic.frame import build_frame
    from pipeline.arctic.roadmap import latlon_point

    frame = build_frame(arctic_params_mod.FrameParams())
    with pytest.raises(arctic_params_mod.ArcticError, match=r"roadmap.goal .* outside the planning region .* lat 67..80"):
        latlon_point(frame, [85.0, -100.0], "roadmap.goal")
    with pytest.raises(arctic_params_mod.ArcticError, match="outside the planning region"):
        latlon_point(frame, [72.0, -140.0], "roadmap.start")
    assert latlon_point(frame, [74.3, -80.0], "roadmap.start").shape == (2,)


def test_a_frame_crs_that_stretches_distances_is_refused():
    # before: EPSG:3857 was accepted as a metric frame; at 75 N one planning unit was ~26 km, not 100 km
    from pipeline.arctic.frame import build_frame

    with pytest.raises(arctic_params_mod.ArcticError, match=r"EPSG:3857' stretches distances by up to \d+%"):
        build_frame(arctic_params_mod.FrameParams(crs="EPSG:3857"))
    build_frame(arctic_params_mod.FrameParams(crs="EPSG:3411"))
