"""Typed parameters of the Arctic chain (the ``arctic:`` section of params.yaml).

:class:`ArcticParams` holds one model per stage of the chain; its defaults are
the one source of truth (params.yaml repeats them, checked by a test).
Positions are ``[lat, lon]`` in degrees; lengths in planning units unless a
name says ``_km``.
"""
from __future__ import annotations

import re

from typing import Literal, Optional, Union, get_args

from pydantic import Field, field_validator, model_validator

from ..core.config import Float, Int, StrictModel, check_rule
from ..core.errors import PipelineError

__all__ = ["ArcticError", "ArcticParams", "IngestParams", "Era5Params", "FrameParams", "ObstacleParams",
           "RoadmapParams", "GpFitParams", "ImportanceParams", "ScenarioAssemblyParams", "CaseParams",
           "SettingParams", "ObjectiveParams", "CASE_NAME_PATTERN", "VesselParams",
           "ICE_CLASS_LIMITS", "ICE_CLASS_SOURCE", "IceClass", "PresetName"]


class ArcticError(PipelineError, ValueError):
    """Bad Arctic-stage input (land start/goal, empty region, missing file); the message names the cause."""


LatLon = tuple[Float, Float]

#: The input presets (``pipeline.arctic.ingest.PRESETS`` holds their files; a test keeps the two equal).
PresetName = Literal["nsidc0081_2024-08-20", "g02202_2021-12-31", "cmip6_2020-04"]


class IngestParams(StrictModel):
    #: ``preset`` (a file of the shared data directory), ``file`` (``input``) or ``era5`` (downloaded).
    source: Literal["preset", "file", "era5"] = "preset"
    #: source=preset: which one (null allowed for the other sources, which do not read it).
    preset: Optional[PresetName] = "nsidc0081_2024-08-20"
    #: source=file: a path or glob (relative to the data directory or the working directory).
    input: Optional[str] = None
    #: null: the preset's / auto-detected.
    variable: Optional[str] = None
    #: YYYY-MM-DD, YYYY-MM or [START, END] (mean); null: the preset's.
    date: Union[None, str, list[str]] = None
    #: null: auto (era5 | nsidc | cmip6).
    layout: Optional[Literal["era5", "nsidc", "cmip6"]] = None

    @model_validator(mode="after")
    def _file_needs_input(self):
        if self.source == "file" and not self.input:
            raise ValueError("source 'file' needs 'input' (a path or glob)")
        if self.source == "preset" and self.preset is None:
            raise ValueError(f"source 'preset' needs 'preset' (one of {', '.join(get_args(PresetName))})")
        return self


class Era5Params(StrictModel):
    dataset: Literal["reanalysis-era5-single-levels", "derived-era5-single-levels-daily-statistics"] = \
        "reanalysis-era5-single-levels"
    #: [first, last] day, YYYY-MM-DD.
    dates: tuple[str, str] = ("2024-08-20", "2024-08-20")
    times: list[str] = ["12:00"]
    download_dir: str = "data/raw/era5"

    @model_validator(mode="after")
    def _rules(self):
        import datetime as _dt

        for i, d in enumerate(self.dates):
            try:
                _dt.date.fromisoformat(d)
            except ValueError:
                check_rule(False, f"dates[{i}]", d, "must be a date YYYY-MM-DD")
        check_rule(self.dates[0] <= self.dates[1], "dates", list(self.dates), "must be [first, last] with first <= last")
        for t in self.times:
            check_rule(re.fullmatch(r"([01][0-9]|2[0-3]):[0-5][0-9]", t) is not None, "times", t,
                       "must hold times HH:MM")
        return self


class FrameParams(StrictModel):
    lat_min: Float = Field(67.0, ge=-90, le=90)
    lat_max: Float = Field(80.0, ge=-90, le=90)
    lon_min: Float = Field(-130.0, ge=-180, le=180)
    lon_max: Float = Field(-60.0, ge=-180, le=180)
    #: a projected (metric) CRS, e.g. EPSG:3413 or EPSG:3411.
    crs: str = "EPSG:3413"
    #: projected metres per planning unit.
    scale: Float = Field(1.0e5, gt=0)
    #: planning grid cell size (planning units).
    grid_spacing: Float = Field(0.25, gt=0)

    @model_validator(mode="after")
    def _ordered(self):
        if not self.lat_min < self.lat_max:
            raise ValueError(f"lat_min ({self.lat_min}) must be < lat_max ({self.lat_max})")
        if not self.lon_min < self.lon_max:
            raise ValueError(f"lon_min ({self.lon_min}) must be < lon_max ({self.lon_max})")
        return self


class ObstacleParams(StrictModel):
    #: null: <data_dir>/cartopy.
    cartopy_dir: Optional[str] = None
    resolution: Literal["10m", "50m", "110m"] = "50m"
    #: conservative simplification tolerance (planning units; 0.075 = 7.5 km).
    simplify_tol: Float = Field(0.075, ge=0)
    buffer_factors: list[Float] = Field([1.0, 1.25, 1.5, 2.0, 3.0], min_length=1)
    #: ``hull``: a small island becomes its convex hull (one no-go piece); ``keep``: unchanged.
    small_islands: Literal["hull", "keep"] = "hull"
    #: planning units^2 (1 unit^2 = 10^4 km^2).
    small_island_area: Float = Field(0.05, ge=0)


class RoadmapParams(StrictModel):
    #: [lat, lon] (Lancaster Sound).
    start: LatLon = (74.3, -80.0)
    #: [lat, lon] (Amundsen Gulf).
    goal: LatLon = (70.8, -124.0)
    #: ``geodesic`` (farthest-point in water distance) or ``lattice``.
    scheme: Literal["geodesic", "lattice"] = "geodesic"
    #: scheme geodesic: target vertex count after pruning (start and goal included).
    n_vertices: Int = Field(30, ge=2, le=500)
    #: scheme lattice (planning units).
    spacing: Float = Field(2.0, gt=0)
    #: vertices' distance from land (planning units).
    clearance: Float = Field(0.1, ge=0)
    candidate_spacing: Float = Field(0.1, gt=0)
    #: keep candidates with d(s, p) + d(p, g) <= factor * d(s, g).
    corridor_factor: Float = Field(1.6, ge=1)
    max_edge_length: Float = Field(5.0, gt=0)
    #: bridge Voronoi neighbours whose graph path is longer than this x the water path.
    detour_factor: Float = Field(1.3, ge=1)
    #: cap on optional (non-connecting) bridge vertices.
    max_extra_vertices: Int = Field(15, ge=0, le=500)
    prune_off_path: bool = True

    @field_validator("start", "goal")
    @classmethod
    def _latlon(cls, v):
        lat, lon = v
        if not (-90 <= lat <= 90 and -180 <= lon <= 180):
            raise ValueError(f"[lat, lon] = {list(v)} is out of range")
        return v

    @model_validator(mode="after")
    def _rules(self):
        check_rule(tuple(self.start) != tuple(self.goal), "goal", list(self.goal), "must differ from start")
        return self


class GpFitParams(StrictModel):
    #: seeded subsample of ocean cells used for the marginal-likelihood fit.
    n_points: Int = Field(1000, ge=10, le=20_000)
    n_restarts: Int = Field(2, ge=0, le=50)


ImportancePoint = tuple[str, Float, Float, Float, Float]


class ImportanceParams(StrictModel):
    #: a NetCDF file with lat/lon coordinates; null: the Gaussian bumps of ``points``.
    raster: Optional[str] = None
    variable: Optional[str] = None
    #: added everywhere in free space (relative to the bump weights).
    floor: Float = Field(0.05, ge=0)
    #: named regions: [name, lat, lon, radius_km, weight].
    points: list[ImportancePoint] = [
        ("Lancaster Sound", 74.2, -84.0, 150.0, 1.0),
        ("Barrow Strait", 74.4, -95.0, 150.0, 1.0),
        ("Viscount Melville Sound", 74.0, -106.0, 200.0, 0.8),
        ("M'Clintock Channel", 71.8, -102.0, 150.0, 0.6),
        ("Amundsen Gulf", 70.6, -122.0, 150.0, 0.8),
    ]
    n_test_points: Int = Field(30, ge=1, le=5000)


class ScenarioAssemblyParams(StrictModel):
    #: scenario files are named ``<name>_<case>_<setting>``.
    name: str = "arctic_caa"
    #: budget = budget_factor x the shortest roadmap path from start to goal.
    budget_factor: Float = Field(1.5, ge=1)


class SettingParams(StrictModel):
    """A sampling model and an objective the Arctic scenarios are planned with.

    Sampling: a fixed ``n_measurements`` whatever the route's length, or
    underway sampling, one measurement every ``measurement_spacing`` planning
    units (0.25 = 25 km) so that the count follows the length. Objective:
    ``trace`` (the paper's: the posterior trace at the test points drawn from
    the importance density) or ``weighted_variance`` (the importance-weighted
    posterior variance over the water cells of the grid, on the quadrature
    nodes of ``arctic.objective``).
    """

    n_measurements: Optional[Int] = Field(None, ge=2, le=2000)
    measurement_spacing: Optional[Float] = Field(None, gt=0)
    objective: Literal["trace", "weighted_variance"] = "trace"
    #: one line for tables and the report.
    label: str = ""

    @model_validator(mode="after")
    def _one_sampling(self):
        if (self.n_measurements is None) == (self.measurement_spacing is None):
            raise ValueError("give exactly one of n_measurements (a fixed count) and measurement_spacing "
                             "(underway sampling, planning units)")
        return self


class ObjectiveParams(StrictModel):
    """The ``weighted_variance`` objective's quadrature of the water cells.

    The water cells reachable from the start are grouped into ``n_nodes``
    clusters by importance-weighted k-means (seeded by ``arctic.seed``); a
    node sits at its cluster's weighted centroid and carries the cluster's
    share of the importance, so ``sum_j w_j var(node_j)`` approximates
    ``sum_cells I~ var(cell)``. The nodes are dense where the importance is
    high; the approximation error on the graph route is in the scenario
    stage's metrics.
    """

    n_nodes: Int = Field(150, ge=1, le=2000)


#: A case name becomes part of file and stage names (``arctic_plan@april``).
CASE_NAME_PATTERN = r"^[a-z][a-z0-9_]{0,31}$"


class CaseParams(StrictModel):
    """One ice case of the Arctic chain: its own sea-ice field, GP fit, scenarios, plans and maps."""

    #: shown in tables and figures.
    label: str
    #: what the field is, stated next to every result of the case.
    kind: Literal["observations", "model output", "reanalysis"] = "observations"
    ingest: IngestParams = IngestParams()


def _default_cases() -> dict:
    return {
        "summer": CaseParams(label="summer: NSIDC-0081, 2024-08-20", kind="observations",
                             ingest=IngestParams(preset="nsidc0081_2024-08-20")),
        "winter": CaseParams(label="winter: G02202 CDR, 2021-12-31", kind="observations",
                             ingest=IngestParams(preset="g02202_2021-12-31")),
        "april": CaseParams(label="April: CMIP6 CanESM5 ssp245, 2020-04", kind="model output",
                            ingest=IngestParams(preset="cmip6_2020-04")),
    }


def _default_settings() -> dict:
    return {
        "paper": SettingParams(n_measurements=60, objective="trace",
                               label="60 measurements, trace at the test points (the paper's)"),
        "underway": SettingParams(measurement_spacing=0.25, objective="weighted_variance",
                                  label="underway every 25 km, importance-weighted variance of the map"),
    }

    @model_validator(mode="after")
    def _rules(self):
        from ..core.scenario import LIMITS

        check_rule(self.n_measurements <= LIMITS["n_measurements"], "n_measurements", self.n_measurements,
                   f"must be <= {LIMITS['n_measurements']} (the scenario schema's bound)")
        return self


class ArcticParams(StrictModel):
    #: null: the top-level data_dir, else $PIPELINE_DATA_DIR, else ../shared/data.
    data_dir: Optional[str] = None
    #: shared outputs (frame, land, roadmap, importance) here, each case's in ``cases/<case>/``.
    out_dir: str = "data/processed/arctic"
    #: shared metrics here, each case's in ``<case>/``.
    metrics_dir: str = "metrics/arctic"
    seed: Int = Field(0, ge=0)
    era5: Era5Params = Era5Params()
    frame: FrameParams = FrameParams()
    obstacles: ObstacleParams = ObstacleParams()
    roadmap: RoadmapParams = RoadmapParams()
    gp: GpFitParams = GpFitParams()
    importance: ImportanceParams = ImportanceParams()
    objective: ObjectiveParams = ObjectiveParams()
    scenario: ScenarioAssemblyParams = ScenarioAssemblyParams()
    #: the ice cases, each with its own field; DVC runs the per-case stages once per entry.
    cases: dict[str, CaseParams] = Field(default_factory=_default_cases, min_length=1, max_length=20)
    #: the sampling models and objectives every case is planned with.
    settings: dict[str, SettingParams] = Field(default_factory=_default_settings, min_length=1, max_length=10)

    @field_validator("cases", "settings")
    @classmethod
    def _names(cls, v: dict) -> dict:
        import re

        for name in v:
            if not re.match(CASE_NAME_PATTERN, name):
                raise ValueError(f"name {name!r} must be lower-case letters, digits and '_', starting with a "
                                 f"letter, at most 32 characters (it becomes part of file and stage names)")
        return v

    def case(self, name: str) -> CaseParams:
        """The case ``name``; :class:`ArcticError` naming the cases when there is none."""
        if name not in self.cases:
            raise ArcticError(f"unknown case {name!r}; arctic.cases has {sorted(self.cases)}")
        return self.cases[name]


# --------------------------------------------------------------------------- the vessel (params ``vessel:``)

# The vessel: which sea ice it may enter, the safety buffer around the rest, its speed.
#
# Ice-class table (:data:`ICE_CLASS_LIMITS`): a *simplification* that maps a Polar
# Class to one maximum total sea-ice concentration the ship may enter.
#
# Source and caveats. The Polar Classes PC1 (strongest) to PC7 are defined by the
# IACS Unified Requirements for Polar Class Ships, UR I1 "Polar Class Descriptions
# and Application" (IACS, 2016 rev.), which describe them by ice conditions (PC1:
# year-round operation in all polar waters ... PC7: summer/autumn operation in thin
# first-year ice, which may include old ice inclusions). Real operational limits are
# assessed with IMO's POLARIS (MSC.1/Circ.1519, 2016): a Risk Index Outcome
# ``RIO = sum_i C_i * RIV_i`` over the ice types present, with class- and
# ice-type-specific Risk Index Values, where ``RIO >= 0`` means "normal operation".
# POLARIS needs the ice *type* (stage of development) of every cell, which a
# concentration raster does not give. The table below therefore assumes the
# concentration is first-year ice of the thickest type the class is rated for and
# keeps only a concentration threshold: it is this project's illustrative
# POLARIS-style simplification, **not** a value published by IACS or IMO, and must
# not be used for real navigation decisions.


#: Polar Class -> maximum total sea-ice concentration (fraction) the ship may enter
#: (this project's simplification; see the module docstring for the source and caveats).
ICE_CLASS_LIMITS: dict[str, float] = {
    "PC1": 1.0,
    "PC2": 1.0,
    "PC3": 0.9,
    "PC4": 0.9,
    "PC5": 0.8,
    "PC6": 0.7,
    "PC7": 0.6,
}

#: The source statement written next to the limit in metrics and reports.
ICE_CLASS_SOURCE = ("Polar Class per IACS UR I1; concentration limit = simplified POLARIS-style "
                    "threshold (IMO MSC.1/Circ.1519), this project's simplification")

IceClass = Literal["PC1", "PC2", "PC3", "PC4", "PC5", "PC6", "PC7"]


class VesselParams(StrictModel):
    """The ``vessel:`` section: the ice the ship may enter, buffer, speed, name and cross-track limits.

    ``ice_class`` maps a Polar Class (IACS Unified Requirements UR I1, "Polar Class
    Descriptions and Application") to a concentration limit through
    :data:`ICE_CLASS_LIMITS`, a POLARIS-style (IMO MSC.1/Circ.1519) *simplification*
    made by this project (see the comment above the table): not a value published by
    IACS or IMO, and not for navigation.

    Give ``max_concentration`` (a fraction) or ``ice_class`` (then set
    ``max_concentration: null``); :attr:`concentration_limit` is the one in force.
    """

    #: the highest sea-ice concentration (fraction) the ship may enter; cells above it are no-go.
    max_concentration: Optional[Float] = Field(0.7, ge=0, le=1)
    #: Polar Class (PC1-PC7), mapped to a limit by ICE_CLASS_LIMITS; null: use max_concentration.
    ice_class: Optional[IceClass] = None
    #: safety buffer around no-go ice (km).
    buffer_km: Float = Field(10.0, ge=0, le=500)
    #: cruising speed (knots) for the cruise plan's ETAs; at least 0.5 kn, a research ship under way
    #: (slower, she is on station or drifting, not steaming a route; a speed near 0 would put the
    #: ETAs past any calendar date).
    speed_knots: Float = Field(12.0, ge=0.5, le=40)
    #: the ship's name, written into the route files (RTZ ``vesselName``, GPX and KML names).
    name: str = "Research vessel"
    #: cross-track limits of every route leg (nautical miles; RTZ ``portsideXTD``/``starboardXTD``,
    #: below 10 NM by the RTZ schema); route files keep their legs within the smaller one of the
    #: verified route.
    portside_xtd_nm: Float = Field(0.5, gt=0, lt=10)
    starboard_xtd_nm: Float = Field(0.5, gt=0, lt=10)
    #: treat cells of unknown concentration (pole hole, missing data) as no-go.
    unknown_is_nogo: bool = True

    @field_validator("name")
    @classmethod
    def _one_line(cls, v: str) -> str:
        if not v.strip() or len(v) > 100 or any(ord(c) < 32 or ord(c) == 127 for c in v):
            raise ValueError(f"{v!r} must be 1-100 characters of one line of text (no control characters)")
        return v

    @model_validator(mode="after")
    def _one_limit(self):
        if self.ice_class is not None and self.max_concentration is not None \
                and "max_concentration" in self.model_fields_set:
            raise ValueError("give either max_concentration or ice_class (set max_concentration: null)")
        if self.ice_class is None and self.max_concentration is None:
            raise ValueError("needs max_concentration or ice_class")
        return self

    @property
    def concentration_limit(self) -> float:
        """The maximum concentration the ship may enter (fraction)."""
        if self.ice_class is not None:
            return ICE_CLASS_LIMITS[self.ice_class]
        return float(self.max_concentration)

    def limit_source(self) -> str:
        if self.ice_class is not None:
            return f"{self.ice_class}: {ICE_CLASS_SOURCE}"
        return "vessel.max_concentration"

