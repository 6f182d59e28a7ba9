"""Route files for the bridge, the cruise office and the GIS, one module per format.

Every file is drawn from a :class:`~.plan.CruisePlan`, which only a
:class:`~.verified.VerifiedRoute` makes (:mod:`pipeline.reporting.export`
is the one path that verifies, plans and writes):

========  ==========================================  =============================
format    module                                      for
========  ==========================================  =============================
rtz       :mod:`.rtz` (RTZ 1.2, IEC 61174)            the ship's ECDIS
gpx       :mod:`.gpx` (GPX 1.1 + OpenCPN extensions)  chart plotter, OpenCPN
kml       :mod:`.kml` (KML 2.2, simplekml)            Google Earth
geojson   :mod:`.geojson` (RFC 7946)                  GIS
csv, tex  :mod:`.schedule` (station schedule)         cruise office, proposal
nc        :mod:`.maps` (CF-1.8 NetCDF maps)           GIS (posterior maps per plan)
========  ==========================================  =============================
"""
from __future__ import annotations

from .maps import MAP_LAYERS, MapError, maps_dataset, write_map_netcdf
from .plan import CruisePlan, CruiseSettings, Station, Waypoint, cruise_plan, iso_utc, parse_departure, summary
from .verified import VerifiedRoute, verify_for_export

__all__ = ["CruisePlan", "CruiseSettings", "Station", "Waypoint", "cruise_plan", "iso_utc", "parse_departure",
           "summary", "VerifiedRoute", "verify_for_export", "MAP_LAYERS", "MapError", "maps_dataset",
           "write_map_netcdf"]
