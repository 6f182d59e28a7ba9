"""RTZ 1.2 (IEC 61174 route exchange format) for a ship's ECDIS, valid against ``rtz_1_2.xsd``.

* ``routeInfo``: route name, author, status (the verifier's verdict and the
  certified numbers; "not for navigation without the bridge's checks"), the
  validity period from the departure to the last ETA, the vessel's name and
  its service speed;
* ``waypoints``: the cruise plan's waypoints (stations ``S001``... and
  turning points ``W001``..., ids 1, 2, ... in route order, revision 0),
  positions in WGS 84 decimal degrees with nine decimals; every leg (the
  ``leg`` of a waypoint is the leg that arrives there) a loxodrome with the
  vessel's portside and starboard cross-track limits (NM), repeated in
  ``defaultWaypoint``; a station carries an extension with its id and
  posterior standard deviation;
* ``schedules``: one calculated schedule, ETD at the first waypoint and the
  ETA (and speed, knots) at every other.

Decimals are written in fixed notation (``xsd:decimal`` has no exponent).
"""
from __future__ import annotations

import xml.etree.ElementTree as ET

from .plan import CruisePlan, iso_utc, summary

__all__ = ["cruise_rtz", "RTZ_NS"]

#: The RTZ 1.2 namespace.
RTZ_NS = "http://www.cirm.org/RTZ/1/2"


def _q(tag: str) -> str:
    return f"{{{RTZ_NS}}}{tag}"


def _dec(v: float, digits: int) -> str:
    s = f"{float(v):.{digits}f}"
    return "0." + "0" * digits if s.lstrip("-").strip("0.") == "" else s


def _leg(parent, plan: CruisePlan):
    s = plan.settings
    return ET.SubElement(parent, _q("leg"), {"portsideXTD": _dec(s.portside_xtd_nm, 3),
                                             "starboardXTD": _dec(s.starboard_xtd_nm, 3),
                                             "geometryType": "Loxodrome"})


def cruise_rtz(plan: CruisePlan) -> str:
    """RTZ 1.2 XML text of ``plan`` (module docstring)."""
    s = plan.settings
    root = ET.Element(_q("route"), {"version": "1.2"})
    ET.SubElement(root, _q("routeInfo"), {
        "routeName": plan.name, "routeAuthor": "ipp-pipeline", "routeStatus": summary(plan),
        "validityPeriodStart": iso_utc(s.departure), "validityPeriodStop": iso_utc(plan.arrival),
        "vesselName": s.vessel_name, "vesselServiceMin": _dec(s.speed_knots, 2),
        "vesselServiceMax": _dec(s.speed_knots, 2)})
    wps = ET.SubElement(root, _q("waypoints"))
    _leg(ET.SubElement(wps, _q("defaultWaypoint")), plan)
    sd = {st.id: st.posterior_sd for st in plan.stations}
    for k, w in enumerate(plan.waypoints):
        el = ET.SubElement(wps, _q("waypoint"), {"id": str(w.id), "revision": "0", "name": w.name})
        ET.SubElement(el, _q("position"), {"lat": _dec(w.lat, 9), "lon": _dec(w.lon, 9)})
        if k > 0:
            _leg(el, plan)
        if w.station:
            ET.SubElement(ET.SubElement(el, _q("extensions")), _q("extension"), {
                "manufacturer": "ipp-pipeline", "name": "station", "version": "1",
                "station": w.station, "posteriorSD": _dec(sd[w.station], 6)})
    sch = ET.SubElement(ET.SubElement(root, _q("schedules")), _q("schedule"),
                        {"id": "1", "name": f"{s.speed_knots:g} kn from {iso_utc(s.departure)}"})
    calc = ET.SubElement(sch, _q("calculated"))
    for k, w in enumerate(plan.waypoints):
        attrs = {"waypointId": str(w.id)}
        attrs.update({"etd": iso_utc(w.eta)} if k == 0 else {"eta": iso_utc(w.eta), "speed": _dec(s.speed_knots, 2)})
        ET.SubElement(calc, _q("scheduleElement"), attrs)
    ET.register_namespace("", RTZ_NS)
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
