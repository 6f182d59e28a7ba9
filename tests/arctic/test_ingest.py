"""Sea-ice reader: shared real files, test-written ERA5/NSIDC layouts, CF decoding, errors."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from pipeline.arctic import era5
from pipeline.arctic.ingest import MASK_MEANINGS, PRESETS, IngestError, ingest_command, ingest_file, open_field, parse_date_spec, read_sea_ice
from pipeline.core.paths import resolve_data_dir

DATA = resolve_data_dir()
needs_data = pytest.mark.skipif(not (DATA / "seaice").is_dir(), reason="shared data dir not available")
CODE = {m: i for i, m in enumerate(MASK_MEANINGS)}


# --------------------------------------------------------------------------- helpers writing files

def write_era5(path, days, lon360=True, packed=False, expver=False, time_name="valid_time", fill=0.5):
    """ERA5-layout file: latitude descending, siconc fraction, NaN over a land block."""
    lat = np.arange(80.0, 66.9, -1.0)
    lon = np.arange(230.0, 300.1, 2.0) if lon360 else np.arange(-130.0, -59.9, 2.0)
    t = pd.to_datetime(days)
    data = np.full((len(t), lat.size, lon.size), fill, dtype=np.float32)
    for k in range(len(t)):
        data[k] += 0.1 * k
    data[:, 3:6, 4:8] = np.nan                                   # land
    ds = xr.Dataset(
        {"siconc": ((time_name, "latitude", "longitude"), data,
                    {"units": "(0 - 1)", "long_name": "Sea ice area fraction"})},
        coords={time_name: t, "latitude": lat, "longitude": lon, "number": 0},
    )
    if expver:
        ds = ds.expand_dims(expver=["0001", "0005"]).transpose(time_name, "expver", "latitude", "longitude")
        v = ds["siconc"].values.copy()
        v[:, 1] = np.nan                                         # ERA5T half empty
        ds["siconc"] = (ds["siconc"].dims, v, {"units": "(0 - 1)"})
    else:
        ds = ds.assign_coords(expver=(time_name, ["0001"] * len(t)))
    enc = {}
    if packed:
        enc["siconc"] = {"dtype": "int16", "scale_factor": 1.0 / 30000, "add_offset": 0.0, "_FillValue": -32767}
    ds.to_netcdf(path, encoding=enc)
    return path


def write_nsidc(path, variable="F17_ICECON", date="2024-08-20"):
    """NSIDC-0081-layout file: uint8 * 0.004 with flags 251-254 and fill 255, EPSG:3411 x/y."""
    x = np.arange(-2_000_000.0, -1_000_000.0, 25_000.0)
    y = np.arange(0.0, -1_000_000.0, -25_000.0)
    raw = np.full((1, y.size, x.size), 125, dtype=np.uint8)       # 0.5
    raw[0, 0, :4] = [251, 252, 253, 254]
    raw[0, 1, 0] = 255
    raw[0, 2, 0] = 250                                            # 1.0
    raw[0, 2, 1] = 0
    ds = xr.Dataset(
        {variable: (("time", "y", "x"), raw, {
            "units": "Fraction between 0.0 - 1.0", "grid_mapping": "crs",
            "flag_values": np.array([251, 252, 253, 254], np.uint8),
            "flag_meanings": "pole_hole_mask unused coast land",
            "valid_range": np.array([0, 250], np.uint8), "scale_factor": 0.004, "add_offset": 0.0,
            "_FillValue": np.uint8(255)}),
         "crs": ((), b"", {"srid": "urn:ogc:def:crs:EPSG::3411", "grid_mapping_name": "polar_stereographic"})},
        coords={"time": pd.to_datetime([date]), "x": ("x", x, {"units": "meters"}),
                "y": ("y", y, {"units": "meters"})},
    )
    ds.to_netcdf(path)
    return path


# --------------------------------------------------------------------------- real files

@needs_data
@pytest.mark.parametrize("preset", sorted(PRESETS))
def test_presets_read_as_fraction(preset):
    p = PRESETS[preset]
    ds = read_sea_ice(p["input"], p["variable"], p["date"], data_dir=DATA)
    sic, mask = ds["sic"].values, ds["mask"].values
    assert ds["lat"].shape == sic.shape == ds["lon"].shape
    valid = mask == 0
    assert valid.sum() > 1000
    assert np.all(np.isfinite(sic[valid])) and np.all(np.isnan(sic[~valid]))
    assert np.nanmin(sic) >= 0.0 and np.nanmax(sic) <= 1.0
    assert np.nanmax(sic) > 0.9                                   # real ice present in every file
    assert np.all((ds["lon"].values[np.isfinite(ds["lon"].values)] >= -180) &
                  (ds["lon"].values[np.isfinite(ds["lon"].values)] < 180))


@needs_data
def test_nsidc0081_flags_and_scale_from_attributes():
    raw = xr.open_dataset(DATA / PRESETS["nsidc0081_2024-08-20"]["input"], mask_and_scale=False)
    r = raw["F18_ICECON"].values[0]
    ds = read_sea_ice(PRESETS["nsidc0081_2024-08-20"]["input"], "F18_ICECON", data_dir=DATA)
    m = ds["mask"].values
    assert np.all(m[r == 254] == CODE["land"])
    assert np.all(m[r == 253] == CODE["coast"])
    assert np.all(m[r == 251] == CODE["pole_hole"])
    assert np.all(m[r == 255] == CODE["missing"])
    ok = r <= 250
    np.testing.assert_allclose(ds["sic"].values[ok], r[ok] * 0.004, atol=1e-6)
    assert ds.attrs["layout"] == "nsidc" and "stere" in ds.attrs["crs"]


@needs_data
def test_g02202_lakes_and_percent_free_units():
    ds = read_sea_ice(PRESETS["g02202_2021-12-31"]["input"], data_dir=DATA)
    assert ds.attrs["variable"] == "cdr_seaice_conc"             # auto-detected
    raw = xr.open_dataset(DATA / PRESETS["g02202_2021-12-31"]["input"], mask_and_scale=False)
    r = raw["cdr_seaice_conc"].values[0]
    assert np.all(ds["mask"].values[r == 252] == CODE["lake"])
    np.testing.assert_allclose(ds["sic"].values[r <= 100], r[r <= 100] * 0.01, atol=1e-6)
    # winter: the Canadian Arctic Archipelago is nearly fully ice covered
    caa = (ds["lat"] > 70) & (ds["lat"] < 78) & (ds["lon"] > -120) & (ds["lon"] < -90)
    assert float(ds["sic"].where(caa).mean()) > 0.9


@needs_data
def test_cmip6_percent_to_fraction_and_month_selection():
    p = PRESETS["cmip6_2020-04"]["input"]
    ds = read_sea_ice(p, "siconc", "2020-04", data_dir=DATA)
    raw = xr.open_dataset(DATA / p)["siconc"].isel(time=3).values
    np.testing.assert_allclose(ds["sic"].values[np.isfinite(raw)], raw[np.isfinite(raw)] / 100, rtol=1e-6)
    # a day inside the month resolves through time_bnds
    d = read_sea_ice(p, "siconc", "2020-04-03", data_dir=DATA)
    np.testing.assert_array_equal(d["sic"].values, ds["sic"].values)
    # a range of two months is their mean
    r = read_sea_ice(p, "siconc", ["2020-03-01", "2020-04-30"], data_dir=DATA)
    assert r.attrs["n_times"] == 2 and "mean" in r.attrs["time_reduction"]


# --------------------------------------------------------------------------- test-written layouts

@pytest.mark.parametrize("lon360", [True, False])
@pytest.mark.parametrize("packed", [False, True])
def test_era5_layout(tmp_path, lon360, packed):
    f = write_era5(tmp_path / "e.nc", ["2024-08-20"], lon360=lon360, packed=packed)
    ds = read_sea_ice(f)
    assert ds.attrs["layout"] == "era5" and ds.attrs["variable"] == "siconc"
    lon = ds["lon"].values
    assert lon.min() >= -130 - 1e-9 and lon.max() <= -60 + 1e-9
    assert ds["lat"].values[0, 0] == 80.0                          # native (descending) order kept
    assert int((ds["mask"].values == CODE["land"]).sum()) == 12
    np.testing.assert_allclose(np.nanmean(ds["sic"].values), 0.5, atol=1e-4)


def test_era5_expver_combined(tmp_path):
    f = write_era5(tmp_path / "e.nc", ["2024-08-20", "2024-08-21"], expver=True, time_name="time")
    ds = read_sea_ice(f, date="2024-08-21")
    np.testing.assert_allclose(np.nanmean(ds["sic"].values), 0.6, atol=1e-5)


def test_era5_multifile_range_mean_is_lazy(tmp_path):
    days = pd.date_range("2024-08-01", "2024-08-06").strftime("%Y-%m-%d")
    for d in days:
        write_era5(tmp_path / f"era5_{d}.nc", [d], fill=0.2 + 0.1 * int(d[-1]))
    ds = read_sea_ice(str(tmp_path / "era5_*.nc"), date=["2024-08-02", "2024-08-04"])
    # fills 0.4, 0.5, 0.6 -> mean 0.5
    np.testing.assert_allclose(np.nanmean(ds["sic"].values), 0.5, atol=1e-5)
    assert ds.attrs["n_times"] == 3
    one = read_sea_ice(str(tmp_path / "era5_*.nc"), date="2024-08-06")
    np.testing.assert_allclose(np.nanmean(one["sic"].values), 0.8, atol=1e-5)


def test_nsidc_layout_flags(tmp_path):
    f = write_nsidc(tmp_path / "n.nc")
    ds = read_sea_ice(f, date="2024-08-20")
    m, s = ds["mask"].values, ds["sic"].values
    assert list(m[0, :4]) == [CODE["pole_hole"], CODE["missing"], CODE["coast"], CODE["land"]]
    assert m[1, 0] == CODE["missing"]
    assert s[2, 0] == pytest.approx(1.0) and s[2, 1] == 0.0 and s[3, 3] == pytest.approx(0.5)
    assert np.isnan(s[0, :4]).all()
    # projection round trip: x/y -> lat/lon -> x/y
    import pyproj

    t = pyproj.Transformer.from_crs("EPSG:4326", "EPSG:3411", always_xy=True)
    x, y = t.transform(ds["lon"].values, ds["lat"].values)
    xx, yy = np.meshgrid(ds["x"].values, ds["y"].values)
    np.testing.assert_allclose(x, xx, atol=1e-3)
    np.testing.assert_allclose(y, yy, atol=1e-3)


def test_ingest_command_writes_normalised_file(tmp_path, capsys):
    f = write_nsidc(tmp_path / "n.nc")
    out = tmp_path / "out" / "field.nc"
    ingest_command(str(f), None, None, str(out))
    assert "valid" in capsys.readouterr().out
    ds = open_field(out)
    assert set(ds.data_vars) == {"sic", "mask"} and ds["lat"].dims == ("y", "x")
    assert np.isnan(ds["sic"].values[0, 0]) and np.nanmax(ds["sic"].values) <= 1.0
    assert not list(out.parent.glob(".*"))                        # no temporary left behind


# --------------------------------------------------------------------------- errors

def test_missing_file(tmp_path):
    with pytest.raises(IngestError, match="not found"):
        read_sea_ice(tmp_path / "nope.nc")
    with pytest.raises(IngestError, match="not found"):
        read_sea_ice(str(tmp_path / "*.nc"))


def test_unknown_variable(tmp_path):
    f = write_nsidc(tmp_path / "n.nc")
    with pytest.raises(IngestError, match="unknown variable 'F99_ICECON'.*F17_ICECON"):
        read_sea_ice(f, "F99_ICECON")


def test_date_not_in_file(tmp_path):
    f = write_era5(tmp_path / "e.nc", ["2024-08-20"])
    with pytest.raises(IngestError, match="2024-09-01 is not in"):
        read_sea_ice(f, date="2024-09-01")
    with pytest.raises(IngestError, match="YYYY-MM-DD"):
        read_sea_ice(f, date="20/08/2024")


def test_all_masked(tmp_path):
    f = write_era5(tmp_path / "e.nc", ["2024-08-20"], fill=np.nan)
    with pytest.raises(IngestError, match="masked"):
        read_sea_ice(f)


def test_date_spec_parsing():
    assert parse_date_spec("2020-04") == (20200401, 20200431, "2020-04")
    assert parse_date_spec(["2024-08-01", "2024-08-31"])[:2] == (20240801, 20240831)
    assert parse_date_spec(None) is None
    with pytest.raises(IngestError):
        parse_date_spec(["2024-08-31", "2024-08-01"])


def test_data_dir_precedence(monkeypatch, tmp_path):
    monkeypatch.setenv("PIPELINE_DATA_DIR", str(tmp_path))
    assert resolve_data_dir() == tmp_path
    assert resolve_data_dir("/elsewhere") == __import__("pathlib").Path("/elsewhere")
    monkeypatch.delenv("PIPELINE_DATA_DIR")
    assert resolve_data_dir().parts[-2:] == ("shared", "data")


# --------------------------------------------------------------------------- ERA5 requests


def _requests(dates, area, **kw):
    """era5.build_requests with the ``arctic.era5`` params defaults (dataset, times), updated by ``kw``."""
    from pipeline.arctic.params import Era5Params

    ep = Era5Params()
    return era5.build_requests(dates, area, **{"dataset": ep.dataset, "times": ep.times, **kw})


def test_era5_requests_per_month():
    reqs = _requests(["2024-08-30", "2024-09-02"], era5.era5_area(67, 80, -130, -60))
    assert [r[1]["month"] for r in reqs] == [["08"], ["09"]]
    ds, r, name = reqs[0]
    assert ds == "reanalysis-era5-single-levels"
    assert r["variable"] == ["sea_ice_cover"] and r["area"] == [80.0, -130.0, 67.0, -60.0]
    assert r["data_format"] == "netcdf" and r["day"] == ["30", "31"] and name.endswith(".nc")
    d = _requests("2024-08-20", [80, -130, 67, -60], dataset="derived-era5-single-levels-daily-statistics")
    assert d[0][1]["daily_statistic"] == "daily_mean" and d[0][1]["day"] == ["20"]
    with pytest.raises(era5.Era5Error):
        _requests("2024-08-20", [67, -130, 80, -60])
    with pytest.raises(era5.Era5Error):
        _requests("2024-08-20", [80, -130, 67, -60], dataset="era6")


def test_era5_download_without_credentials(tmp_path):
    reqs = _requests("2024-08-20", [80, -130, 67, -60])
    env = {"CDSAPI_RC": str(tmp_path / "missing_rc")}
    assert not era5.cds_config_present(env)
    with pytest.raises(era5.Era5Error, match="credentials"):
        era5.download(reqs, tmp_path, environ=env)


def test_era5_download_with_fake_client_then_ingest(tmp_path):
    class Fake:
        def retrieve(self, dataset, request, target):
            write_era5(target, [f"{request['year'][0]}-{request['month'][0]}-{d}" for d in request["day"]])

    reqs = _requests(["2024-08-20", "2024-08-21"], [80, -130, 67, -60])
    paths = era5.download(reqs, tmp_path / "raw", client_factory=Fake)
    ds = ingest_file(str(tmp_path / "raw" / "era5_siconc_*.nc"), date=["2024-08-20", "2024-08-21"])
    assert ds.attrs["n_times"] == 2 and len(paths) == 1


def test_preset_names_match_the_presets_files():
    """The params' preset names and the ingest module's preset files are one list (no third copy)."""
    from typing import get_args

    from pipeline.arctic.params import PresetName

    assert set(get_args(PresetName)) == set(PRESETS)
