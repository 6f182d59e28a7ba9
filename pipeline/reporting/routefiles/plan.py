"""The cruise plan: a verified route in lon/lat with its stations, waypoints and schedule.

:func:`cruise_plan` takes a :class:`~.verified.VerifiedRoute` (so no file is
ever drawn from an unverified route) and the ship's :class:`CruiseSettings`
and computes, once, everything the route files share:

* the *track*: the verified polyline sampled every quarter of the smaller
  cross-track limit (all its vertices kept), in WGS 84 lon/lat, with the
  cumulative geodesic distance in nautical miles;
* the *stations*: one per measurement, at its arc-length position on the
  polyline (where the verifier checked the measurements lie), with its
  distance from the start, its ETA at ``speed_knots`` from the departure
  (whole seconds, UTC) and the GP posterior standard deviation of the field
  there given all the route's measurements (the scenario's kernel; the
  variance does not depend on the measured values);
* the *waypoints*: the stations plus the Douglas-Peucker turning points that
  keep the loxodrome legs within the smaller cross-track limit of the track
  (:mod:`.legs`, with a 2 % margin), numbered from 1 in route order.

Distances and times follow the track; an ECDIS recomputing them along the
loxodrome legs gets the same to within the cross-track limit.
"""
from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime, timedelta, timezone

import numpy as np

from ...core.routes import RouteError
from .geo import NM_M, geodesic_nm, lonlat_transform
from .legs import dense_track, thin_to_legs
from .verified import VerifiedRoute

__all__ = ["CruiseSettings", "CruisePlan", "Station", "Waypoint", "cruise_plan", "parse_departure", "iso_utc", "summary",
           "THIN_MARGIN"]

#: The legs keep this fraction of the cross-track limit in reserve (the local metric's error is < 0.1 %).
THIN_MARGIN = 0.02


def parse_departure(departure) -> datetime:
    """A departure time (ISO 8601 string or datetime) as an aware UTC datetime."""
    if isinstance(departure, datetime):
        t = departure
    else:
        try:
            t = datetime.fromisoformat(str(departure).replace("Z", "+00:00"))
        except ValueError:
            raise RouteError(f"departure {departure!r} is not an ISO 8601 time such as 2024-08-20T00:00:00Z") from None
    return (t if t.tzinfo else t.replace(tzinfo=timezone.utc)).astimezone(timezone.utc)


def iso_utc(t: datetime) -> str:
    """``YYYY-MM-DDTHH:MM:SSZ``."""
    return t.astimezone(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


@dataclass(frozen=True)
class CruiseSettings:
    """The ship and the schedule: speed (knots), departure (aware UTC), name, cross-track limits (NM)."""

    speed_knots: float
    departure: datetime
    vessel_name: str
    portside_xtd_nm: float
    starboard_xtd_nm: float

    @classmethod
    def from_vessel(cls, vessel, departure) -> "CruiseSettings":
        """From the ``vessel:`` params (:class:`pipeline.arctic.params.VesselParams`) and a departure time."""
        return cls.make(vessel.speed_knots, departure, vessel.name, vessel.portside_xtd_nm, vessel.starboard_xtd_nm)

    @classmethod
    def make(cls, speed_knots, departure, vessel_name, portside_xtd_nm, starboard_xtd_nm) -> "CruiseSettings":
        """Checked settings; :class:`~pipeline.core.routes.RouteError` for a non-positive speed or limit or a bad time."""
        if not (isinstance(speed_knots, (int, float)) and 0 < float(speed_knots) < float("inf")):
            raise RouteError(f"ship speed must be > 0 knots, got {speed_knots!r}")
        for k, v in (("portside_xtd_nm", portside_xtd_nm), ("starboard_xtd_nm", starboard_xtd_nm)):
            if not (isinstance(v, (int, float)) and 0 < float(v) < 10):
                raise RouteError(f"vessel.{k} must lie in (0, 10) nautical miles, got {v!r}")
        return cls(float(speed_knots), parse_departure(departure), str(vessel_name), float(portside_xtd_nm),
                   float(starboard_xtd_nm))

    @property
    def xtd_m(self) -> float:
        """The smaller cross-track limit (m)."""
        return min(self.portside_xtd_nm, self.starboard_xtd_nm) * NM_M


@dataclass(frozen=True)
class Station:
    """One measurement station: id ``S001``..., 0-based ``index``, position, distance, ETA, posterior sd."""

    id: str
    index: int
    lat: float
    lon: float
    nm: float
    eta: datetime
    posterior_sd: float


@dataclass(frozen=True)
class Waypoint:
    """One route waypoint, numbered from 1; ``station`` names the station it is, if any."""

    id: int
    name: str
    lat: float
    lon: float
    nm: float
    eta: datetime
    station: str | None


@dataclass(frozen=True)
class CruisePlan:
    """A verified route as a cruise plan (module docstring)."""

    name: str
    verified: VerifiedRoute
    settings: CruiseSettings
    track_lonlat: np.ndarray      # (m, 2) lon, lat
    track_nm: np.ndarray          # (m,) cumulative geodesic NM
    stations: tuple
    waypoints: tuple
    prior_sd: float

    @property
    def properties(self) -> dict:
        """The certified route properties (:mod:`.verified`)."""
        return self.verified.properties

    @property
    def length_nm(self) -> float:
        return float(self.track_nm[-1])

    @property
    def arrival(self) -> datetime:
        return self.waypoints[-1].eta

    @property
    def departure(self) -> datetime:
        return self.settings.departure


def _posterior_sd(scenario, pts: np.ndarray) -> np.ndarray:
    from ...core.gp import posterior_mean_var

    if len(pts) == 0:
        return np.zeros(0)
    _, var = posterior_mean_var(scenario.kernel, pts, np.zeros(len(pts)), pts)
    return np.sqrt(var)


def _etas(nm: np.ndarray, settings: CruiseSettings) -> list[datetime]:
    """The ETA (whole seconds, UTC) at each cumulative distance ``nm`` at the ship's constant speed.

    :class:`~pipeline.core.routes.RouteError` naming the departure and speed when the
    schedule runs past the last date a :class:`~datetime.datetime` holds (the year 9999).
    """
    hours = nm / settings.speed_knots
    t0 = settings.departure
    try:
        return [t0 + timedelta(seconds=round(3600.0 * h)) for h in hours]
    except OverflowError:
        raise RouteError(f"the schedule ends after the year 9999: {float(nm[-1]):.1f} NM at "
                         f"{settings.speed_knots:g} kn (vessel.speed_knots) take {float(hours[-1]):.4g} h from "
                         f"arctic_plan.departure {iso_utc(t0)}; choose an earlier departure or a higher speed") from None


def cruise_plan(verified: VerifiedRoute, settings: CruiseSettings) -> CruisePlan:
    """The cruise plan of a verified route (see the module docstring)."""
    if not isinstance(verified, VerifiedRoute):
        raise TypeError("cruise_plan needs a VerifiedRoute (pipeline.reporting.export.verify_for_export)")
    sc = verified.scenario
    if len(verified.path) == 0:
        raise RouteError(f"route of scenario {sc.name!r} has no points to export")
    lonlat = lonlat_transform(sc)
    lonlat(verified.path)           # positions checked before the track is sampled at their scale
    tol = settings.xtd_m * (1.0 - THIN_MARGIN)
    pts, st_idx = dense_track(verified.path, verified.n_stations, 0.25 * tol / sc.scale)
    track = lonlat(pts)
    nm = geodesic_nm(track)
    eta = _etas(nm, settings)
    sd = _posterior_sd(sc, pts[st_idx])
    width = max(3, len(str(len(st_idx))))
    stations = tuple(Station(id=f"S{i + 1:0{width}d}", index=i, lat=float(track[j, 1]), lon=float(track[j, 0]),
                             nm=float(nm[j]), eta=eta[j], posterior_sd=float(sd[i])) for i, j in enumerate(st_idx))
    at = {}
    for s, j in zip(stations, st_idx):
        at.setdefault(int(j), s.id)
    wps, turn = [], 0
    for j in thin_to_legs(track, st_idx, tol):
        name = at.get(int(j))
        if name is None:
            turn += 1
            label = f"W{turn:03d}"
        else:
            label = name
        wps.append(Waypoint(id=len(wps) + 1, name=label, lat=float(track[j, 1]), lon=float(track[j, 0]),
                            nm=float(nm[j]), eta=eta[j], station=name))
    method = verified.method
    name = f"{sc.name} {method}" if method else sc.name
    return CruisePlan(name=name, verified=verified, settings=settings, track_lonlat=track, track_nm=nm,
                      stations=stations, waypoints=tuple(wps), prior_sd=float(np.sqrt(sc.kernel.variance)))


def summary(plan: CruisePlan) -> str:
    """One line for a route file's description: the verdict, the certified numbers and the schedule."""
    p = plan.properties
    verdict = ("verified against scenario" if p["feasible"] else
               f"REJECTED by the verifier ({', '.join(p['violations'])}) on scenario")
    parts = [f"{verdict} {p['scenario']} (sha256 {p['scenario_sha256'][:12]})"]
    if "length_km" in p:
        parts.append(f"planned length {p['length_km']:.1f} km of budget {p['budget_km']:.1f} km")
    if "objective" in p:
        parts.append(f"objective J {p['objective']:.6g}")
    s = plan.settings
    parts.append(f"{len(plan.stations)} stations, {plan.length_nm:.1f} NM at {s.speed_knots:g} kn from "
                 f"{iso_utc(s.departure)} to {iso_utc(plan.arrival)}")
    return "; ".join(parts) + "; a planned science route: not for navigation without the bridge's checks"
