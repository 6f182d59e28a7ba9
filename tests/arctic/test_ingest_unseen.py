"""ingest of sea-ice files not seen before: the CRS from CF grid-mapping attributes, globs whose
files disagree (a missing variable, other coordinates) or repeat a time, and an explicit layout that
does not fit.
Each used to exit 0 with a misplaced or silently thinned field, or end in an internal error."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pyproj
import pytest
import xarray as xr

from pipeline.arctic.ingest import IngestError, read_sea_ice
from pipeline.cli import main

EASE2 = pyproj.CRS.from_epsg(6931)                     # EASE-Grid 2.0 North, Lambert azimuthal equal area


def _projected(path, gm_attrs=None, grid_mapping="crs", variable="cdr_seaice_conc", date="2024-08-20"):
    """A 12 x 10 projected (x/y metres) file, 0.5 everywhere; ``gm_attrs`` None: no grid mapping at all."""
    x = np.arange(-1_000_000.0, -750_000.0 + 1, 25_000.0)[:10]
    y = np.arange(-1_000_000.0, -1_300_000.0, -25_000.0)[:12]
    attrs = {"units": "1", "scale_factor": 0.01, "_FillValue": np.uint8(255),
             "valid_range": np.array([0, 100], np.uint8)}
    data_vars = {variable: (("time", "y", "x"), np.full((1, y.size, x.size), 50, np.uint8), attrs)}
    if gm_attrs is not None:
        attrs["grid_mapping"] = grid_mapping
        data_vars["crs"] = ((), np.int32(0), gm_attrs)
    ds = xr.Dataset(data_vars, coords={"time": pd.to_datetime([date]),
                                       "x": ("x", x, {"units": "m", "standard_name": "projection_x_coordinate"}),
                                       "y": ("y", y, {"units": "m", "standard_name": "projection_y_coordinate"})})
    ds.to_netcdf(path)
    return path


def _era5(path, day, lon=None):
    """A one-day ERA5-layout file (fraction, latitude descending)."""
    lat = np.arange(80.0, 66.9, -1.0)
    lon = np.arange(230.0, 300.1, 2.0) if lon is None else np.asarray(lon, float)
    v = np.broadcast_to(np.linspace(0, 1, lon.size, dtype=np.float32), (1, lat.size, lon.size))
    xr.Dataset({"siconc": (("valid_time", "latitude", "longitude"), v.copy(), {"units": "(0 - 1)"})},
               coords={"valid_time": pd.to_datetime([day]), "latitude": lat, "longitude": lon}).to_netcdf(path)
    return path


def _lonlat(crs, ds):
    xx, yy = np.meshgrid(ds["x"].values, ds["y"].values)
    return pyproj.Transformer.from_crs(crs, "EPSG:4326", always_xy=True).transform(xx, yy)


# --------------------------------------------------------------------------- CRS from grid_mapping

def test_crs_from_cf_grid_mapping_attributes_only(tmp_path):
    cf = {k: v for k, v in EASE2.to_cf().items() if k != "crs_wkt"}      # no WKT / proj string / srid
    ds = read_sea_ice(_projected(tmp_path / "ease2.nc", cf))
    lon, lat = _lonlat(EASE2, ds)
    np.testing.assert_allclose(ds["lat"].values, lat, atol=1e-9)
    np.testing.assert_allclose(ds["lon"].values, lon, atol=1e-9)       # was EPSG:3411, ~45 degrees off
    assert "+proj=laea" in ds.attrs["crs"]


def test_no_grid_mapping_at_all_is_still_nsidc_polar_stereographic(tmp_path):
    ds = read_sea_ice(_projected(tmp_path / "bare.nc", None))
    lon, lat = _lonlat("EPSG:3411", ds)
    np.testing.assert_allclose(ds["lat"].values, lat, atol=1e-9)
    np.testing.assert_allclose(ds["lon"].values, lon, atol=1e-9)


@pytest.mark.parametrize("gm_attrs, grid_mapping, match", [
    ({"grid_mapping_name": "polar_stereographic"}, "crs", "grid_mapping variable 'crs' of 'cdr_seaice_conc' "
                                                          "does not define a CRS"),
    ({"grid_mapping_name": "no_such_projection"}, "crs", "does not define a CRS.*no_such_projection"),
    ({"long_name": "a grid mapping with nothing in it"}, "crs", "does not define a CRS .*has none of"),
    ({"proj4text": "+proj=nonsense"}, "crs", "does not define a CRS .*proj4text"),
    (EASE2.to_cf(), "projection", "'grid_mapping' = 'projection' names no variable"),
])
def test_grid_mapping_without_a_usable_crs_is_an_error_naming_it(tmp_path, capsys, gm_attrs, grid_mapping, match):
    f = _projected(tmp_path / "gm.nc", gm_attrs, grid_mapping=grid_mapping)
    with pytest.raises(IngestError, match=match) as exc:
        read_sea_ice(f)
    assert str(exc.value).startswith("gm.nc: ")
    assert main(["ingest", "--input", str(f), "--out", str(tmp_path / "o.nc")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("error: gm.nc: ") and err.count("\n") == 1 and not (tmp_path / "o.nc").exists()


# --------------------------------------------------------------------------- globs whose files disagree

def test_glob_file_without_the_variable_is_named(tmp_path, capsys):
    _projected(tmp_path / "d_20240820.nc", None, variable="F18_ICECON")
    _projected(tmp_path / "d_20240915.nc", None, variable="F17_ICECON", date="2024-09-15")
    glob = str(tmp_path / "d_*.nc")
    with pytest.raises(IngestError, match=r"d_20240915\.nc: unknown variable 'F18_ICECON'"):
        read_sea_ice(glob, "F18_ICECON")           # was: a "mean over 2 times" of day 1 alone
    with pytest.raises(IngestError, match=r"d_20240915\.nc: unknown variable 'F18_ICECON'"):
        read_sea_ice(glob, "F18_ICECON", "2024-09-15")     # was: "every cell ... is masked"
    assert main(["ingest", "--input", glob, "--variable", "F18_ICECON", "--out", str(tmp_path / "o.nc")]) == 1
    err = capsys.readouterr().err
    assert "d_20240915.nc: unknown variable 'F18_ICECON'" in err and err.count("\n") == 1
    assert not (tmp_path / "o.nc").exists()


def test_glob_file_on_other_longitudes_is_named(tmp_path):
    _era5(tmp_path / "e_20240820.nc", "2024-08-20")
    _era5(tmp_path / "e_20240821.nc", "2024-08-21", lon=np.arange(-130.0, -59.9, 2.0))  # the same cells, -180..180
    with pytest.raises(IngestError, match=r"e_20240821\.nc: coordinate 'longitude' differs from the first "
                                          r"file's .*e_20240820\.nc.*36 of 36 values differ"):
        read_sea_ice(str(tmp_path / "e_*.nc"))     # was: combined by position (join="override")


def test_glob_file_on_another_grid_size_is_named(tmp_path):
    _era5(tmp_path / "e_20240820.nc", "2024-08-20")
    _era5(tmp_path / "e_20240821.nc", "2024-08-21", lon=np.arange(230.0, 300.1, 1.0))
    with pytest.raises(IngestError, match=r"e_20240821\.nc: coordinate 'longitude' .*: shape \(71,\) against \(36,\)"):
        read_sea_ice(str(tmp_path / "e_*.nc"))


def test_glob_files_on_one_grid_are_combined(tmp_path):
    for d in ("2024-08-20", "2024-08-21"):
        _era5(tmp_path / f"e_{d}.nc", d)
    ds = read_sea_ice(str(tmp_path / "e_*.nc"))
    assert ds.attrs["n_times"] == 2 and np.isfinite(ds["sic"].values).all()


def test_glob_files_holding_the_same_day_are_named(tmp_path, capsys):
    _era5(tmp_path / "e_a.nc", "2024-08-20")
    _era5(tmp_path / "e_b.nc", "2024-08-20")           # a copy of the same day under another name
    _era5(tmp_path / "e_c.nc", "2024-08-21")
    glob = str(tmp_path / "e_*.nc")
    with pytest.raises(IngestError, match=r"repeated time among the selected times: 2024-08-20 00:00:00 at "
                                          r"e_a\.nc step 0, e_b\.nc step 0; each time must appear once"):
        read_sea_ice(glob)                             # was: "mean over 3 times", 2024-08-20 counted twice
    assert read_sea_ice(glob, date="2024-08-21").attrs["n_times"] == 1     # only the selected times count
    assert main(["ingest", "--input", glob, "--out", str(tmp_path / "o.nc")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("error: 3 files (e_a.nc ..): repeated time") and err.count("\n") == 1
    assert not (tmp_path / "o.nc").exists()


def test_file_that_repeats_a_time_step_is_named(tmp_path):
    f = _era5(tmp_path / "e.nc", "2024-08-20")
    with xr.open_dataset(f) as ds:
        rep = ds.load().isel(valid_time=[0, 0])        # like the CMIP6 file with time steps [3, 3, 1]
    rep.to_netcdf(tmp_path / "r.nc")
    with pytest.raises(IngestError, match=r"r\.nc: repeated time .*2024-08-20 00:00:00 at r\.nc step 0, r\.nc step 1"):
        read_sea_ice(tmp_path / "r.nc", date="2024-08-20")


# --------------------------------------------------------------------------- explicit layout

@pytest.mark.parametrize("writer, layout, match", [
    ("projected", "era5", r"layout 'era5' needs 1-D latitude and longitude coordinates, but the file has "
                          r"'x' \(1-D\), 'y' \(1-D\); the file looks like layout 'nsidc'"),
    ("projected", "cmip6", r"layout 'cmip6' needs 2-D latitude and longitude .*looks like layout 'nsidc'"),
    ("era5", "nsidc", r"layout 'nsidc' needs 1-D numeric projected x and y .*'latitude' \(1-D\), "
                      r"'longitude' \(1-D\); the file looks like layout 'era5'"),
    ("era5", "cmip6", r"layout 'cmip6' needs 2-D latitude and longitude"),
])
def test_explicit_layout_that_does_not_fit_is_an_input_error(tmp_path, writer, layout, match):
    f = _projected(tmp_path / "f.nc", None) if writer == "projected" else _era5(tmp_path / "f.nc", "2024-08-20")
    with pytest.raises(IngestError, match=match) as exc:      # was: internal error: KeyError
        read_sea_ice(f, layout=layout)
    assert str(exc.value).startswith("f.nc: ")


def test_arctic_ingest_stage_with_a_wrong_layout_exits_1(tmp_path, capsys):
    import yaml

    f = _era5(tmp_path / "f.nc", "2024-08-20")
    params = {"arctic": {"out_dir": str(tmp_path / "arctic"), "metrics_dir": str(tmp_path / "metrics"),
                         "cases": {"c": {"label": "x", "ingest": {"source": "file", "input": str(f),
                                                                  "layout": "nsidc"}}}},
              "arctic_plan": {"baseline_case": "c"}, "arctic_sweep": {"case": "c"},
              "arctic_ice": {"case": "c"}, "arctic_summary": {"target_case": "c"}}
    (tmp_path / "p.yaml").write_text(yaml.safe_dump(params))
    assert main(["stage", "arctic_ingest@c", "--params", str(tmp_path / "p.yaml")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("error: f.nc: layout 'nsidc' needs") and err.count("\n") == 1
    assert not (tmp_path / "arctic" / "cases" / "c" / "seaice.nc").exists()


def test_unstructured_mesh_is_refused_at_once(tmp_path):
    n = 500
    rng = np.random.default_rng(0)
    f = tmp_path / "mesh.nc"
    xr.Dataset({"siconc": (("time", "ncells"), rng.uniform(0, 100, (1, n)).astype(np.float32), {"units": "%"})},
               coords={"time": pd.to_datetime(["2020-04-16"]),
                       "lat": ("ncells", rng.uniform(60, 90, n), {"units": "degrees_north"}),
                       "lon": ("ncells", rng.uniform(-180, 180, n), {"units": "degrees_east"})}).to_netcdf(f)
    with pytest.raises(IngestError, match="mesh.nc: the coordinates of layout 'era5' share the one "
                                          "dimension 'ncells'"):     # was: an ncells x ncells meshgrid, exit 4
        read_sea_ice(f)


def test_a_case_from_a_file_may_leave_the_preset_null_but_a_preset_case_may_not(tmp_path, capsys):
    """A case copied from the presets' block with ``source: file`` and ``preset: null`` is read
    from its file (the preset is not used); ``source: preset`` with no preset is one clear error."""
    import yaml

    from pipeline.arctic.params import IngestParams

    assert IngestParams(source="file", input="x.nc", preset=None).preset is None
    f = _era5(tmp_path / "f.nc", "2024-08-20")
    base = {"arctic_plan": {"baseline_case": "c"}, "arctic_sweep": {"case": "c"},
            "arctic_ice": {"case": "c"}, "arctic_summary": {"target_case": "c"}}
    for ingest, code in (({"source": "file", "preset": None, "input": str(f)}, 0),
                         ({"source": "preset", "preset": None}, 1)):
        params = {"arctic": {"out_dir": str(tmp_path / "arctic"), "metrics_dir": str(tmp_path / "metrics"),
                             "cases": {"c": {"label": "x", "ingest": ingest}}}, **base}
        (tmp_path / "p.yaml").write_text(yaml.safe_dump(params))
        assert main(["stage", "arctic_ingest@c", "--params", str(tmp_path / "p.yaml")]) == code
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "arctic.cases.c.ingest" in err and "source 'preset' needs 'preset'" in err
    assert (tmp_path / "arctic" / "cases" / "c" / "seaice.nc").exists()     # from the file case
