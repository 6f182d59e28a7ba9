"""GPX 1.1 for chart plotters and OpenCPN (gpxpy), valid against the GPX 1.1 schema.

One route (``rte``) through the cruise plan's waypoints (stations and
turning points, each with its ETA as ``time``) carrying OpenCPN's voyage
planning extensions ``opencpn:planned_speed`` (knots) and
``opencpn:planned_departure`` (ISO 8601 UTC) in the namespace
``http://www.opencpn.org`` (declared on the root, prefix ``opencpn``, which
OpenCPN matches literally); then one waypoint (``wpt``) per station with its
ETA and a description (distance, posterior standard deviation). Extensions
sit inside ``<extensions>``, which the schema admits from any other
namespace, so the file stays schema-valid. GDAL's GPX driver reads it
(layers ``routes``, ``route_points``, ``waypoints``).
"""
from __future__ import annotations

from .plan import CruisePlan, iso_utc, summary

__all__ = ["cruise_gpx", "OPENCPN_NS"]

#: OpenCPN's GPX extension namespace.
OPENCPN_NS = "http://www.opencpn.org"


def _ext(tag: str, text: str):
    import xml.etree.ElementTree as ET

    e = ET.Element(f"{{{OPENCPN_NS}}}{tag}")
    e.text = text
    return e


def cruise_gpx(plan: CruisePlan) -> str:
    """GPX 1.1 text of ``plan`` (module docstring)."""
    import gpxpy.gpx

    s = plan.settings
    g = gpxpy.gpx.GPX()
    g.nsmap["opencpn"] = OPENCPN_NS
    g.creator = "ipp-pipeline"
    g.name = plan.name
    g.description = summary(plan)
    for st in plan.stations:
        g.waypoints.append(gpxpy.gpx.GPXWaypoint(
            latitude=st.lat, longitude=st.lon, time=st.eta, name=st.id, symbol="Circle", type="station",
            description=(f"station {st.id} ({s.vessel_name}), {st.nm:.2f} NM from the start, ETA {iso_utc(st.eta)}, "
                         f"posterior sd {st.posterior_sd:.4g} (prior {plan.prior_sd:.4g})")))
    rte = gpxpy.gpx.GPXRoute(name=plan.name, description=g.description)
    rte.extensions += [_ext("planned_speed", f"{s.speed_knots:.2f}"),
                       _ext("planned_departure", iso_utc(s.departure))]
    for w in plan.waypoints:
        rte.points.append(gpxpy.gpx.GPXRoutePoint(latitude=w.lat, longitude=w.lon, time=w.eta, name=w.name,
                                                  type="station" if w.station else "turn"))
    g.routes.append(rte)
    return g.to_xml(version="1.1")
