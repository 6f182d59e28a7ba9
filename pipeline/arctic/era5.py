"""ERA5 sea-ice cover download through the Copernicus CDS API (cdsapi).

:func:`build_requests` turns a date range and a lat/lon box into CDS request
dictionaries (one per calendar month, since CDS takes the cartesian product of
``year`` x ``month`` x ``day``); :func:`download` retrieves them with cdsapi.
Without a cdsapi configuration (``CDSAPI_URL`` + ``CDSAPI_KEY`` environment
variables, or the file named by ``CDSAPI_RC``, default ``~/.cdsapirc``) or
without the ``cdsapi`` package, :class:`Era5Error` explains what is missing.
Only the *presence* of the configuration is checked here; its content is
cdsapi's business.
"""
from __future__ import annotations

import datetime as dt
import os
from pathlib import Path
from typing import Callable, Sequence
from ..core.errors import PipelineError

__all__ = ["Era5Error", "DATASETS", "era5_area", "build_requests", "cds_config_present", "download"]

DATASETS = ("reanalysis-era5-single-levels", "derived-era5-single-levels-daily-statistics")


class Era5Error(PipelineError, RuntimeError):
    """ERA5 download impossible (no credentials, no cdsapi) or a bad request."""


def era5_area(lat_min: float, lat_max: float, lon_min: float, lon_max: float) -> list[float]:
    """CDS ``area`` [N, W, S, E] in degrees from a lat/lon box (lon in -180..180)."""
    if not (-90 <= lat_min < lat_max <= 90):
        raise Era5Error(f"need -90 <= lat_min < lat_max <= 90, got {lat_min}, {lat_max}")
    if not (-180 <= lon_min < lon_max <= 180):
        raise Era5Error(f"need -180 <= lon_min < lon_max <= 180, got {lon_min}, {lon_max}")
    return [float(lat_max), float(lon_min), float(lat_min), float(lon_max)]


def _days(start: str, end: str) -> list[dt.date]:
    try:
        a, b = dt.date.fromisoformat(str(start)), dt.date.fromisoformat(str(end))
    except ValueError as exc:
        raise Era5Error(f"ERA5 dates must be YYYY-MM-DD: {exc}") from None
    if b < a:
        raise Era5Error(f"ERA5 date range ends before it starts: {start} .. {end}")
    return [a + dt.timedelta(days=i) for i in range((b - a).days + 1)]


def build_requests(
    dates: Sequence[str] | str,
    area: Sequence[float],
    *,
    dataset: str,
    times: Sequence[str],
    variable: str = "sea_ice_cover",
    daily_statistic: str = "daily_mean",
) -> list[tuple[str, dict, str]]:
    """CDS requests for ``dates`` (a day or [start, end]) over ``area`` [N, W, S, E].

    Returns a list of ``(dataset, request, suggested_filename)``, one per
    month. ``reanalysis-era5-single-levels`` asks for the instantaneous field
    at ``times`` (``data_format: netcdf``, unarchived);
    ``derived-era5-single-levels-daily-statistics`` asks for the
    ``daily_statistic`` of hourly data in UTC.
    """
    if dataset not in DATASETS:
        raise Era5Error(f"dataset must be one of {DATASETS}, got {dataset!r}")
    if len(area) != 4:
        raise Era5Error(f"area must be [N, W, S, E], got {area!r}")
    n, w, s, e = (float(v) for v in area)
    if not (n > s and e > w):
        raise Era5Error(f"area must be [N, W, S, E] with N > S and E > W, got {list(area)}")
    start, end = (dates, dates) if isinstance(dates, str) else tuple(dates)
    by_month: dict[tuple[int, int], list[int]] = {}
    for d in _days(start, end):
        by_month.setdefault((d.year, d.month), []).append(d.day)
    out = []
    for (y, m), days in sorted(by_month.items()):
        req = {
            "product_type": ["reanalysis"],
            "variable": [variable],
            "year": [f"{y:04d}"],
            "month": [f"{m:02d}"],
            "day": [f"{d:02d}" for d in days],
            "area": [n, w, s, e],
        }
        if dataset == DATASETS[0]:
            req["time"] = list(times)
            req["data_format"] = "netcdf"
            req["download_format"] = "unarchived"
        else:
            req["product_type"] = "reanalysis"
            req["daily_statistic"] = daily_statistic
            req["time_zone"] = "utc+00:00"
            req["frequency"] = "1_hourly"
        tag = "daily" if dataset != DATASETS[0] else "inst"
        out.append((dataset, req, f"era5_siconc_{tag}_{y:04d}{m:02d}_{days[0]:02d}-{days[-1]:02d}.nc"))
    return out


def cds_config_present(environ: dict | None = None, home: str | os.PathLike | None = None) -> bool:
    """True when a cdsapi configuration exists (environment variables or an rc file)."""
    env = os.environ if environ is None else environ
    if env.get("CDSAPI_URL") and env.get("CDSAPI_KEY"):
        return True
    rc = env.get("CDSAPI_RC") or str(Path(home if home is not None else Path.home()) / ".cdsapirc")
    return Path(rc).is_file()


def download(
    requests: list[tuple[str, dict, str]],
    out_dir: str | os.PathLike,
    *,
    client_factory: Callable | None = None,
    environ: dict | None = None,
) -> list[Path]:
    """Retrieve each request into ``out_dir`` (atomically); existing files are kept.

    ``client_factory`` (default ``cdsapi.Client``) builds the client; tests
    pass a fake. Raises :class:`Era5Error` without credentials or cdsapi.
    """
    from ..core.io import atomic_path

    if client_factory is None:
        if not cds_config_present(environ):
            raise Era5Error(
                "ERA5 was selected but no CDS API credentials were found: set CDSAPI_URL and "
                "CDSAPI_KEY, or create ~/.cdsapirc (see https://cds.climate.copernicus.eu/how-to-api), "
                "or select a local preset (arctic.ingest.source: preset)"
            )
        try:
            import cdsapi
        except ImportError:
            raise Era5Error("ERA5 was selected but the 'cdsapi' package is not installed") from None
        client_factory = cdsapi.Client
    out_dir = Path(out_dir)
    client = client_factory()
    paths = []
    for dataset, req, name in requests:
        target = out_dir / name
        if not target.is_file():
            with atomic_path(target) as tmp:
                client.retrieve(dataset, req, str(tmp))
        paths.append(target)
    return paths
