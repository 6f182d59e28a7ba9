"""Ingest inputs at the boundary: ranges with ':', days of the file's calendar, coordinates and 1-D/0-D
variables, --out checks."""
import numpy as np
import pytest
import xarray as xr

from pipeline.arctic.ingest import IngestError, parse_date_spec, read_sea_ice
from pipeline.cli import main

from tests.arctic.test_ingest import write_era5


def test_colon_range_as_documented():
    assert parse_date_spec("2024-08-01:2024-08-31")[:2] == (20240801, 20240831)
    assert parse_date_spec("2024-08-01/2024-08-31")[:2] == (20240801, 20240831)
    with pytest.raises(IngestError, match="ends before"):
        parse_date_spec("2024-08-31:2024-08-01")


def test_range_of_months_as_documented(tmp_path, capsys):
    assert parse_date_spec("2020-04:2020-06")[:2] == (20200401, 20200631)   # 1 April to the end of June
    assert parse_date_spec("2020-04/2020-06-15")[:2] == (20200401, 20200615)
    assert parse_date_spec(["2020-04-20", "2020-05"])[:2] == (20200420, 20200531)
    with pytest.raises(IngestError, match=r"date '2020-4' is not YYYY-MM-DD or YYYY-MM"):
        parse_date_spec("2020-4:2020-06")
    with pytest.raises(IngestError, match="ends before"):
        parse_date_spec("2020-06:2020-04")
    f = write_era5(tmp_path / "e.nc", ["2020-03-31", "2020-04-01", "2020-05-15", "2020-06-30", "2020-07-01"])
    out = tmp_path / "o.nc"
    assert main(["ingest", "--input", str(f), "--date", "2020-04:2020-06", "--out", str(out)]) == 0  # was: exit 1
    assert "mean over 3 times" in capsys.readouterr().out and out.exists()


def test_coordinate_and_low_dimensional_variables(tmp_path):
    f = write_era5(tmp_path / "e.nc", ["2024-08-20", "2024-08-21"])
    with xr.open_dataset(f) as ds:
        ds = ds.load()
    ds["profile"] = (("latitude",), np.zeros(ds.sizes["latitude"]))
    ds["scalar"] = ((), 1.0)
    ds["series"] = (("valid_time",), np.zeros(2))
    g = tmp_path / "g.nc"
    ds.to_netcdf(g)
    with pytest.raises(IngestError, match="'latitude' is a coordinate"):
        read_sea_ice(g, "latitude")
    for v in ("profile", "scalar", "series"):
        with pytest.raises(IngestError, match=f"variable '{v}' has dimensions"):
            read_sea_ice(g, v)
    out = read_sea_ice(g, "siconc", "2024-08-20:2024-08-21")
    assert out.attrs["n_times"] == 2


def test_ingest_cli_out_checks(tmp_path, capsys):
    f = write_era5(tmp_path / "e.nc", ["2024-08-20"])
    before = f.read_bytes()
    assert main(["ingest", "--input", str(f), "--out", str(f)]) == 1
    assert "overwrite the input" in capsys.readouterr().err and f.read_bytes() == before
    assert main(["ingest", "--input", str(f), "--out", str(tmp_path)]) == 1
    assert "is a directory" in capsys.readouterr().err
    assert main(["ingest", "--input", str(f), "--variable", "longitude", "--out", str(tmp_path / "o.nc")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "coordinate" in err[0] and not (tmp_path / "o.nc").exists()


def _noleap_days(path):
    """ERA5-layout file of the days 2020-02-27, 02-28 and 03-01 of a ``noleap`` calendar (no 02-29)."""
    t = xr.date_range("2020-02-27", periods=3, freq="D", calendar="noleap", use_cftime=True)
    lat, lon = np.arange(80.0, 66.9, -1.0), np.arange(-130.0, -59.9, 2.0)
    ds = xr.Dataset({"siconc": (("time", "latitude", "longitude"), np.full((3, lat.size, lon.size), 0.5, np.float32),
                                {"units": "1"})},
                    coords={"time": t, "latitude": lat, "longitude": lon})
    ds.to_netcdf(path)
    return path


@pytest.mark.parametrize("day, calendar, rule", [
    ("2024-02-30", "proleptic_gregorian", "2024-02 has days 1..29"),         # xarray writes this calendar
    ("2024-04-31", "proleptic_gregorian", "2024-04 has days 1..30"),
    ("2024-08-00", "proleptic_gregorian", "2024-08 has days 1..31"),
    ("2020-02-29", "noleap", "2020-02 has days 1..28"),
])
def test_day_that_does_not_exist_in_the_calendar_is_refused(tmp_path, capsys, day, calendar, rule):
    f = (write_era5(tmp_path / "e.nc", ["2024-02-20", "2024-04-20", "2024-08-20"]) if calendar != "noleap"
         else _noleap_days(tmp_path / "e.nc"))
    out = tmp_path / "o.nc"
    assert main(["ingest", "--input", str(f), "--date", day, "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: --date '{day}'")
    assert f"does not exist in the '{calendar}' calendar of e.nc ({rule})" in err[0]
    assert not out.exists()
    with pytest.raises(IngestError, match="does not exist"):               # also in a range
        read_sea_ice(f, date=f"{day[:8]}01:{day}")


def test_days_that_exist_in_the_calendar_are_read(tmp_path):
    f = write_era5(tmp_path / "e.nc", ["2024-02-29"])
    assert read_sea_ice(f, date="2024-02-29").attrs["date"] == "2024-02-29"  # leap year
    g = _noleap_days(tmp_path / "n.nc")
    assert read_sea_ice(g, date="2020-02-28").attrs["n_times"] == 1
    assert read_sea_ice(g, date="2020-02-28:2020-03-01").attrs["n_times"] == 2
    assert parse_date_spec("2020-02-30")[:2] == (20200230, 20200230)       # no calendar: 360_day has it
    assert parse_date_spec("2020-02-30", "360_day")[:2] == (20200230, 20200230)
