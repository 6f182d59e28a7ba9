"""The one export path: verify the route, then write its cruise-plan files (formats in :mod:`.routefiles`).

Every route file goes through here: :func:`verify_for_export` runs the
verifier and keeps only the certified properties (scenario, verdict,
recomputed length and objective, the scenario's budget, a registered method
name); :func:`~.routefiles.cruise_plan` turns the verified route into the
shared track, stations, waypoints and schedule; :func:`render` writes one
format; :func:`write_route_files` and :func:`write_export` write files
atomically. A rejected route is written only when the caller says so (the
command line's ``--allow-infeasible``); its files state the verdict.

Formats (:data:`FORMATS`): ``rtz`` (ECDIS), ``gpx`` (chart plotter,
OpenCPN), ``kml`` (Google Earth), ``geojson`` (GIS), ``csv`` (station
schedule, cruise office), ``tex`` (station table, proposal). A file's
suffix must match its format (:func:`format_for_path`); the format follows
from the suffix when not given. :func:`describe_files` lists written files
with their format and purpose (for the report).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.io import atomic_write_text
from ..core.routes import RouteError
from ..core.scenario import Scenario
from .routefiles import CruisePlan, CruiseSettings, VerifiedRoute, cruise_plan, verify_for_export

__all__ = ["FORMATS", "EXPORT_FORMATS", "ExportError", "format_for_path", "verify_for_export", "cruise_plan",
           "FileFormat", "render", "export_route", "write_export", "write_route_files", "route_to_geojson",
           "describe_files"]


class ExportError(RouteError):
    """An export request that cannot be met (unknown format, suffix not matching the format)."""


@dataclass(frozen=True)
class FileFormat:
    """One route-file format: its file suffix, what it is, and who reads it."""

    suffix: str
    format: str
    purpose: str


#: Format name -> :class:`FileFormat`, in the order the cruise-plan files are written.
FORMATS = {
    "rtz": FileFormat(".rtz", "RTZ 1.2 route (IEC 61174)",
                      "ECDIS: waypoints, loxodrome legs with cross-track limits, ETA schedule"),
    "gpx": FileFormat(".gpx", "GPX 1.1 route and waypoints (OpenCPN planned speed and departure)",
                      "chart plotter / OpenCPN: the route with ETAs; stations as waypoints"),
    "kml": FileFormat(".kml", "KML 2.2", "Google Earth: the route line; stations with ETA and posterior sd"),
    "geojson": FileFormat(".geojson", "GeoJSON (RFC 7946, WGS 84)",
                          "GIS: the route line with its verified properties; stations as points"),
    "csv": FileFormat(".csv", "CSV station schedule",
                      "cruise office: stations, positions (deg, deg-min), UTC arrivals, NM, knots, hours"),
    "tex": FileFormat(".tex", "LaTeX booktabs longtable", "proposal: the station table (\\input it)"),
}
#: Format name -> file suffix.
EXPORT_FORMATS = {k: f.suffix for k, f in FORMATS.items()}
#: Other files of a cruise plan that :func:`describe_files` knows.
_OTHER = {".nc": FileFormat(".nc", "NetCDF-4, CF-1.8 (projected x/y, grid mapping, 2-D lat/lon)",
                            "GIS (QGIS, GDAL, xarray): posterior mean, posterior sd and weighted squared error maps")}


def format_for_path(out, fmt: str | None = None) -> str:
    """The format of output ``out``: ``fmt`` when its suffix matches, else inferred from the suffix.

    :class:`ExportError` for an unknown format, an unknown suffix with no
    format, or a suffix that belongs to another format (``--format gpx
    --out x.geojson``).
    """
    suffix = Path(str(out)).suffix.lower()
    by_suffix = {f.suffix: k for k, f in FORMATS.items()}
    if fmt is not None and fmt not in FORMATS:
        raise ExportError(f"unknown export format {fmt!r}; choose one of {', '.join(FORMATS)}")
    if fmt is None:
        if suffix not in by_suffix:
            raise ExportError(f"--out {out}: cannot tell the format from the suffix {suffix or '(none)'!r}; "
                              f"use one of {', '.join(by_suffix)} or give --format")
        return by_suffix[suffix]
    if suffix != FORMATS[fmt].suffix:
        raise ExportError(f"--out {out} does not match --format {fmt}: a {fmt} file must end in "
                          f"{FORMATS[fmt].suffix}" + (f" ({suffix} is {by_suffix[suffix]})" if suffix in by_suffix else ""))
    return fmt


def render(plan: CruisePlan, fmt: str) -> str:
    """The text of ``plan`` in format ``fmt`` (a key of :data:`FORMATS`)."""
    from .routefiles import geojson, gpx, kml, rtz, schedule

    writers = {"rtz": rtz.cruise_rtz, "gpx": gpx.cruise_gpx, "kml": kml.cruise_kml,
               "geojson": lambda p: geojson.dumps(geojson.cruise_geojson(p)),
               "csv": schedule.schedule_csv, "tex": schedule.schedule_tex}
    if fmt not in writers:
        raise ExportError(f"unknown export format {fmt!r}; choose one of {', '.join(FORMATS)}")
    return writers[fmt](plan)


def export_route(route: dict, scenario: Scenario, fmt: str, settings: CruiseSettings) -> str:
    """Verify ``route`` and return its cruise plan as ``fmt`` text (the verdict is in the text)."""
    return render(cruise_plan(verify_for_export(route, scenario), settings), fmt)


def write_export(verified: VerifiedRoute, settings: CruiseSettings, fmt: str, out) -> Path:
    """Write one file ``out`` of format ``fmt`` (checked against its suffix) atomically."""
    fmt = format_for_path(out, fmt)
    text = render(cruise_plan(verified, settings), fmt)
    atomic_write_text(out, text)
    return Path(out)


def write_route_files(verified: VerifiedRoute, settings: CruiseSettings, stem, formats=None) -> list[Path]:
    """Write ``stem`` + suffix for every format of ``formats`` (default: all of :data:`FORMATS`).

    The plan is computed once; every file is rendered before any is written.
    """
    plan = cruise_plan(verified, settings)
    stem = Path(stem)
    texts = [(stem.with_name(stem.name + FORMATS[f].suffix), render(plan, f)) for f in (formats or FORMATS)]
    for p, text in texts:
        atomic_write_text(p, text)
    return [p for p, _ in texts]


def route_to_geojson(route: dict, scenario: Scenario) -> dict:
    """The route itself as a GeoJSON FeatureCollection (lon/lat, WGS 84), verified first.

    The polyline vertices exactly (through ``scenario.crs`` and ``scale``) and
    one Point per measurement; the properties are the certified ones, with
    the verdict. :class:`~pipeline.core.routes.RouteError` when the scenario has no CRS or a
    position has no valid lon/lat.
    """
    from .routefiles.geo import lonlat_transform
    from .routefiles.geojson import route_geojson

    verified = verify_for_export(route, scenario)
    lonlat = lonlat_transform(scenario)
    try:
        meas = np.asarray(route.get("measurements") or [], float).reshape(-1, 2)
    except (TypeError, ValueError):
        meas = np.zeros((0, 2))
    if len(verified.path) == 0:
        raise RouteError(f"route of scenario {scenario.name!r} has no points to export")
    return route_geojson(verified, lonlat, meas)


def describe_files(paths) -> list[tuple[str, str, str]]:
    """``(path, format, purpose)`` for each written cruise-plan file (by its suffix), in the given order."""
    known = {f.suffix: f for f in FORMATS.values()} | _OTHER
    rows = []
    for p in paths:
        f = known.get(Path(str(p)).suffix.lower())
        if f is None:
            raise ExportError(f"{p}: not a cruise-plan file (suffix not one of {', '.join(known)})")
        rows.append((str(p), f.format, f.purpose))
    return rows
