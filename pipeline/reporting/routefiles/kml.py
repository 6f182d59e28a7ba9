"""KML 2.2 for Google Earth (simplekml): the route as a line, the stations as placemarks.

A document named after the route holds a folder ``route`` with the track as
one ``LineString`` (sampled densely, so Google Earth's great-circle segments
follow the ship's track), its description the verifier's verdict and the
certified numbers (the document's description too, after the vessel's name);
and a folder ``stations`` with one point placemark per station: name
``S001``..., a ``TimeStamp`` at its ETA (Google Earth's time slider), a
description naming the station and the vessel (as the GPX waypoints do) and
``ExtendedData`` fields ``station``, ``eta_utc``,
``nm_from_start`` and ``posterior_sd`` (the GP posterior standard deviation
of the field at the station given all the route's measurements, in the
field's units).
"""
from __future__ import annotations

from .plan import CruisePlan, iso_utc, summary

__all__ = ["cruise_kml"]


def cruise_kml(plan: CruisePlan) -> str:
    """KML text of ``plan`` (module docstring)."""
    import simplekml

    vessel = plan.settings.vessel_name
    kml = simplekml.Kml(name=plan.name)
    text = summary(plan)
    kml.document.description = f"{vessel}: {text}"
    line = kml.newfolder(name="route").newlinestring(name=plan.name, description=text,
                                                     coords=[(float(lo), float(la)) for lo, la in plan.track_lonlat])
    line.tessellate = 1
    line.style.linestyle.width = 3
    line.style.linestyle.color = simplekml.Color.red
    folder = kml.newfolder(name="stations")
    for st in plan.stations:
        pt = folder.newpoint(name=st.id, coords=[(st.lon, st.lat)])
        pt.timestamp.when = iso_utc(st.eta)
        pt.description = (f"station {st.id} ({vessel}), ETA {iso_utc(st.eta)}; {st.nm:.2f} NM from the start; "
                          f"posterior sd {st.posterior_sd:.4g} (prior {plan.prior_sd:.4g})")
        for key, value, label in (("station", st.id, "Station"), ("eta_utc", iso_utc(st.eta), "ETA (UTC)"),
                                  ("nm_from_start", f"{st.nm:.3f}", "Distance from start (NM)"),
                                  ("posterior_sd", f"{st.posterior_sd:.6g}", "Posterior standard deviation")):
            pt.extendeddata.newdata(name=key, value=value, displayname=label)
    return kml.kml()
