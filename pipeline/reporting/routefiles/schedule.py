"""The station schedule as cruise-planning tools write it: CSV for the cruise office, LaTeX for a proposal.

One row per station: id, latitude and longitude in decimal degrees and in
degrees and decimal minutes (``74°18.000'N``, ``080°00.000'W``), ISO 8601 UTC
arrival, distance from the previous station and cumulative (nautical miles,
along the track), speed (knots) and transit time from the previous station
(hours). :func:`schedule_rows` computes the rows; :func:`schedule_csv` and
:func:`schedule_tex` (a booktabs ``longtable`` to ``\\input`` into a document
that loads ``booktabs`` and ``longtable``) render them.
"""
from __future__ import annotations

import csv
import io

from .plan import CruisePlan, iso_utc

__all__ = ["schedule_rows", "schedule_csv", "schedule_tex", "degrees_minutes", "SCHEDULE_COLUMNS"]

#: The columns of the station schedule, in order.
SCHEDULE_COLUMNS = ("station", "lat", "lon", "lat_dm", "lon_dm", "arrival_utc", "leg_nm", "cumulative_nm",
                    "speed_kn", "transit_h")


def degrees_minutes(value: float, axis: str) -> tuple[int, float, str]:
    """``(degrees, minutes, hemisphere)`` of a latitude (``axis="lat"``) or longitude, minutes
    rounded to 0.001' (a rounding to 60.000' carries into the degrees)."""
    thousandths = round(abs(float(value)) * 60_000)
    deg, rest = divmod(thousandths, 60_000)
    south_west = value < 0 and thousandths > 0
    hemi = ("S" if south_west else "N") if axis == "lat" else ("W" if south_west else "E")
    return int(deg), rest / 1000.0, hemi


def _dm(value: float, axis: str, degree: str = "°", minute: str = "'") -> str:
    d, m, h = degrees_minutes(value, axis)
    return f"{d:0{2 if axis == 'lat' else 3}d}{degree}{m:06.3f}{minute}{h}"


def schedule_rows(plan: CruisePlan) -> list[dict]:
    """The schedule (module docstring) as dicts keyed by :data:`SCHEDULE_COLUMNS` (numbers unformatted)."""
    rows, prev = [], None
    for st in plan.stations:
        leg = st.nm - prev.nm if prev else 0.0
        hours = (st.eta - prev.eta).total_seconds() / 3600.0 if prev else 0.0
        rows.append({"station": st.id, "lat": st.lat, "lon": st.lon, "lat_dm": _dm(st.lat, "lat"),
                     "lon_dm": _dm(st.lon, "lon"), "arrival_utc": iso_utc(st.eta), "leg_nm": leg,
                     "cumulative_nm": st.nm, "speed_kn": plan.settings.speed_knots, "transit_h": hours})
        prev = st
    return rows


def schedule_csv(plan: CruisePlan) -> str:
    """CSV text: header :data:`SCHEDULE_COLUMNS`, degrees to 6 decimals, NM to 3, hours to 4."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(SCHEDULE_COLUMNS)
    for r in schedule_rows(plan):
        w.writerow([r["station"], f"{r['lat']:.6f}", f"{r['lon']:.6f}", r["lat_dm"], r["lon_dm"], r["arrival_utc"],
                    f"{r['leg_nm']:.3f}", f"{r['cumulative_nm']:.3f}", f"{r['speed_kn']:g}", f"{r['transit_h']:.4f}"])
    return buf.getvalue()


_TEX_SPECIAL = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_",
                "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}",
                "<": r"\textless{}", ">": r"\textgreater{}"}


def tex_escape(text: str) -> str:
    """``text`` with LaTeX's special characters escaped."""
    return "".join(_TEX_SPECIAL.get(c, c) for c in str(text))


def _tex_dm(value: float, axis: str) -> str:
    d, m, h = degrees_minutes(value, axis)
    return f"${d:0{2 if axis == 'lat' else 3}d}^\\circ{m:06.3f}'$\\,{h}"


def schedule_tex(plan: CruisePlan) -> str:
    """A booktabs ``longtable`` of the schedule (arrival to the minute, NM to 0.1, hours to 0.01) with a
    caption naming the route, ship, speed and departure; ``\\footnotesize`` so that it fits an A4/letter page."""
    s = plan.settings
    caption = (f"Station schedule of {plan.name} for {s.vessel_name}: {len(plan.stations)} stations, "
               f"{plan.length_nm:.1f} NM at {s.speed_knots:g} kn, departure {iso_utc(s.departure)}, "
               f"arrival {iso_utc(plan.arrival)}. Distances along the planned track; times UTC.")
    if not plan.properties["feasible"]:
        caption = f"REJECTED by the verifier ({', '.join(plan.properties['violations'])}). " + caption
    head = ("Station & Latitude & Longitude & Arrival & Leg & Cum. & Speed & Transit \\\\\n"
            " & & & (UTC) & (NM) & (NM) & (kn) & (h) \\\\")
    lines = [r"{\footnotesize\setlength{\tabcolsep}{3.5pt}", r"\begin{longtable}{lllrrrrr}",
             r"\caption{" + tex_escape(caption) + r"}\\", r"\toprule", head, r"\midrule", r"\endfirsthead",
             r"\toprule", head, r"\midrule", r"\endhead", r"\bottomrule", r"\endlastfoot"]
    for r in schedule_rows(plan):
        arrival = r["arrival_utc"][:16].replace("T", " ")
        lines.append(" & ".join([tex_escape(r["station"]), _tex_dm(r["lat"], "lat"), _tex_dm(r["lon"], "lon"),
                                 arrival, f"{r['leg_nm']:.1f}", f"{r['cumulative_nm']:.1f}",
                                 f"{r['speed_kn']:g}", f"{r['transit_h']:.2f}"]) + r" \\")
    lines += [r"\end{longtable}", "}"]
    return "% station schedule (needs \\usepackage{booktabs,longtable})\n" + "\n".join(lines) + "\n"
