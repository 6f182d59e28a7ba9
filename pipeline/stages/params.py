"""params.yaml: the one typed, validated parameter tree, read once at the boundary.

:func:`load_params` parses the file and validates it into :class:`Params`;
any problem (unknown key, wrong type, out-of-range value, unknown choice) is a
:class:`ParamsError` whose message names the file, the key, the value and the
rule, e.g. ``params.yaml: refinement.backend must be one of 'composed', 'mx',
'sx'; got 'composd'``. Library functions then receive their own section
(``params.arctic.frame``, a :class:`~pipeline.planning.params.PlannerParams`,
...) and trust it.

Each stage declares the params keys it reads (``PARAMS`` of the stage
registry); :func:`restrict` hands a stage a view that refuses any other key,
and a test checks every declared key against ``dvc.yaml``.
"""
from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal, Optional

from pydantic import Field, ValidationError, field_validator, model_validator

from ..arctic.params import ArcticParams
from ..arctic.params import VesselParams
from ..arctic.params import (FrameParams, GpFitParams, ImportanceParams, ObstacleParams, RoadmapParams,
                             ScenarioAssemblyParams)
from ..core.config import Float, Int, StrictModel, check_rule, describe_validation_error
from ..core.schema import load_yaml
from ..core.errors import PipelineError
from ..core.paths import PROJECT_ROOT, resolve_data_dir
from ..planning.params import MethodName, PlannerParams

__all__ = ["ParamsError", "Params", "ParallelStageParams", "ClusterStageParams", "PlannerStageParams", "BenchmarkSyntheticParams", "ArcticPlanParams", "ArcticSummaryParams",
           "ArcticSweepParams", "ArcticIceParams", "ReportParams", "BenchmarkRandomParams", "StatisticsParams", "RestrictedParams",
           "ReplanParams", "load_params",
           "params_from_dict", "data_dir", "restrict"]


class ParamsError(PipelineError, ValueError):
    """Malformed params; the message names the file, key, value and rule."""


#: ``processes``: long-lived worker processes on this machine; ``dask``: a dask.distributed cluster.
Backend = Literal["processes", "dask"]


class ParallelStageParams(StrictModel):
    """Base of the stage sections that plan many routes at once
    (:func:`~pipeline.experiments.runner.run_pairs`).

    Every stage section names its outputs the same way: ``out_dir`` (data outputs:
    routes, scenarios, ``results.csv``), ``report_dir`` (tables and figures) and
    ``metrics`` (the stage's metrics JSON file); each stage sets their defaults.
    """

    #: plans at once (worker processes, or dask tasks).
    n_jobs: Int = Field(2, ge=1, le=64)
    backend: Backend = "processes"


class ClusterStageParams(ParallelStageParams):
    """A :class:`ParallelStageParams` stage that may also run on a named dask cluster."""

    #: dask scheduler address (``tcp://host:8786``); null: a local cluster.
    scheduler: Optional[str] = None


class PlannerStageParams(StrictModel):
    """Base of the stage sections that plan with their own planner params on top of the shared ones."""

    #: planner params for this stage only, merged over the top-level sections (validated at load).
    overrides: dict[str, Any] = {}


class BenchmarkSyntheticParams(ClusterStageParams, PlannerStageParams):
    """Stage ``benchmark_synthetic``: every method on seeded instances of the fixed map."""

    map: str = "data/scenarios/synthetic_cluttered.yaml"
    n_instances: Int = Field(6, ge=1, le=10_000)
    seed: Int = Field(0, ge=0)
    n_test_points: Int = Field(35, ge=1, le=5000)
    #: 60 samples over a 14 m budget are 0.23 m apart (0.67 kernel lengthscales).
    n_measurements: Int = Field(60, ge=2, le=5000)
    min_separation: Float = Field(1.0, ge=0)
    #: the ablations run on the random layouts (``benchmark_random``) only.
    methods: list[MethodName] = Field(["hierarchical", "hierarchical_coupled", "hierarchical_polish", "graph",
                                       "direct_ipopt", "cmaes", "direct_ipopt_warm", "cmaes_warm"], min_length=1)
    out_dir: str = "data/processed/synthetic"
    report_dir: str = "reports/synthetic"
    metrics: str = "metrics/benchmark_synthetic.json"
    figure_instance: Int = Field(0, ge=0)
    #: nearby initial-guess pairs tried for the two-panel figure.
    direct_candidates: Int = Field(2, ge=1, le=100)
    #: hierarchical must be at least this many times faster (median runtime).
    speedup_targets: dict[str, Float] = {"direct_ipopt": 10.0, "cmaes": 20.0}

    @model_validator(mode="after")
    def _scenario_bounds(self):
        from ..core.scenario import LIMITS

        check_rule(self.n_measurements <= LIMITS["n_measurements"], "n_measurements", self.n_measurements,
                   f"must be <= {LIMITS['n_measurements']} (the scenario schema's bound)")
        return self


Budget = Annotated[Float, Field(gt=0)]


class ArcticPlanParams(ParallelStageParams, PlannerStageParams):
    """Stage ``arctic_plan@CASE``: every method on each setting's scenario of the case at every budget,
    each route sailed ``n_cruises`` times."""

    #: planned on every case and setting: the hierarchical variants and graph-only (the reference).
    methods: list[MethodName] = Field(["hierarchical", "hierarchical_coupled", "graph"], min_length=1)
    #: the slow whole-route baselines, planned on ``baseline_case`` with ``baseline_setting`` only.
    baselines: list[MethodName] = ["direct_ipopt_warm", "cmaes_warm"]
    baseline_case: str = "april"
    baseline_setting: str = "paper"
    #: planning units (100 km): the paper's 4,000 and 6,500 km.
    budgets: list[Budget] = Field([40.0, 65.0], min_length=1, max_length=100)
    #: simulated cruises per route (noise seeds noise_seed .. noise_seed + n_cruises - 1).
    n_cruises: Int = Field(30, ge=2, le=10_000)
    noise_seed: Int = Field(0, ge=0)
    #: bootstrap resamples of the paired intervals (seeded by noise_seed).
    n_boot: Int = Field(2000, ge=100, le=1_000_000)
    #: routes in ``<out_dir>/<case>``, tables and figures in ``<report_dir>/<case>``, metrics in
    #: ``<metrics_dir>/<case>.json``.
    out_dir: str = "data/processed/arctic/plans"
    report_dir: str = "reports/arctic"
    metrics_dir: str = "metrics/arctic/plans"
    #: planner params for this stage only: the composed NLP (cached SX pieces) keeps direct
    #: IPOPT over all 341 Arctic pieces small; the polish starts from the coupled route and checks
    #: every 10th iterate of a rejected attempt (its 150-iteration cap ends between land pieces).
    overrides: dict[str, Any] = {"direct_ipopt_warm": {"backend": "composed", "max_iter": 150, "time_limit_s": 1800.0},
                                 "cmaes_warm": {"max_evals": 1500, "time_limit_s": 1800.0},
                                 "polish": {"start": "coupled", "iterate_step": 10}}
    #: departure of the cruise (ISO 8601, UTC) for the cruise-plan ETAs.
    departure: str = "2024-08-20T00:00:00Z"

    @field_validator("departure")
    @classmethod
    def _iso(cls, v: str) -> str:
        from datetime import datetime

        try:
            t = datetime.fromisoformat(v.replace("Z", "+00:00"))
        except ValueError:
            raise ValueError(f"must be an ISO 8601 time such as 2024-08-20T00:00:00Z, got {v!r}") from None
        if not 1900 <= t.year <= 2200:      # a cruise's ETAs must stay representable dates
            raise ValueError("must be a time between the years 1900 and 2200")
        return v

    @model_validator(mode="after")
    def _graph_reference(self):
        if "graph" not in self.methods:
            raise ValueError("methods must include 'graph' (every method is compared with graph-only)")
        return self


class ArcticSummaryParams(StrictModel):
    """Stage ``arctic_summary``: one table and figure across the cases."""

    report_dir: str = "reports/arctic/summary"
    metrics: str = "metrics/arctic/summary.json"
    #: targets: on ``target_case`` the best variant's weighted RMSE at least ``min_below_graph`` (a fraction)
    #: below graph-only's and, at the high budget, ``min_below_prior`` below the prior-only map's.
    target_case: str = "april"
    min_below_graph: Float = Field(0.15, ge=0, le=1)
    min_below_prior: Float = Field(0.25, ge=0, le=1)


class ArcticSweepParams(ClusterStageParams, PlannerStageParams):
    """Stage ``arctic_sweep``: hierarchical and graph on one case and setting over more budgets."""

    case: str = "april"
    setting: str = "paper"
    methods: list[MethodName] = Field(["hierarchical", "graph"], min_length=1)
    #: planning units (100 km).
    budgets: list[Budget] = Field([25.0, 35.0, 45.0, 55.0, 65.0, 75.0],
                                  min_length=1, max_length=200)
    out_dir: str = "data/processed/arctic/sweep"
    report_dir: str = "reports/arctic_sweep"
    metrics: str = "metrics/arctic_sweep.json"


class ReportParams(StrictModel):
    """Stage ``report``: the cruise report (Markdown + self-contained HTML) and ``docs/results.md``.

    Its inputs are the other stages' outputs, found through their own params
    sections (``arctic_plan.metrics_dir``, ``benchmark_random.metrics``, ...), never
    repeated here.
    """

    out_md: str = "reports/report.md"
    out_html: str = "reports/report.html"
    #: the results page of the documentation, written from the metrics on every run.
    results_md: str = "docs/results.md"
    metrics: str = "metrics/report.json"
    #: the long test split of ``benchmark_random`` (60 instances, run once by hand:
    #: ``python -m pipeline stage benchmark_random --params benchmarks/long_test_split.yaml``);
    #: its section appears when this metrics file exists.
    long_benchmark_metrics: str = "metrics/benchmark_random_long.json"
    long_benchmark_report_dir: str = "reports/random_long"
    #: the full sizes of ``benchmark_scaling`` (too long for dvc repro; run once by hand:
    #: ``python -m pipeline stage benchmark_scaling --params benchmarks/scaling_full.yaml``).
    full_scaling_metrics: str = "metrics/benchmark_scaling_full.json"


class ArcticIceParams(StrictModel):
    """Stages ``arctic_ice`` (no-go ice, the ice-limited scenario and its map) and ``arctic_ice_plan``
    (with vs without the ice limit), on one case and setting."""

    #: the case whose ice the vessel meets (summer: the only season a ship sails the passage).
    case: str = "summer"
    setting: str = "paper"
    #: route budgets compared (planning units, 100 km); each replaces the scenario's budget.
    budgets: list[Float] = Field([40.0, 65.0], min_length=1)
    methods: list[MethodName] = Field(["hierarchical"], min_length=1)
    #: the ice-limited scenario and its inputs: ``<out_dir>/scenario_ice.yaml``, ...
    ice_dir: str = "data/processed/arctic/ice"
    out_dir: str = "data/processed/arctic/ice_routes"
    report_dir: str = "reports/arctic_ice"
    metrics: str = "metrics/arctic_ice_plan.json"
    #: metrics of the arctic_ice stage (no-go cells, pieces, roadmap).
    ice_metrics: str = "metrics/arctic_ice.json"


class ReplanParams(StrictModel):
    """Stage ``arctic_replan`` / command ``replan``: receding-horizon replanning at sea."""

    scenario: str = "data/processed/arctic/ice/scenario_ice.yaml"
    method: MethodName = "hierarchical"
    #: stations executed per leg before replanning.
    stations_per_leg: Int = Field(10, ge=1, le=10_000)
    #: re-fit l, s2, noise by marginal likelihood on the stations measured so far.
    refit: bool = False
    #: re-fit only once at least this many stations are measured.
    refit_min_points: Int = Field(20, ge=5)
    #: seed of the simulated measurement noise.
    seed: Int = Field(0, ge=0)
    #: the ship's position joins the roadmap by straight free edges to vertices within this (planning units).
    connect_max_length: Float = Field(5.0, gt=0)
    out_dir: str = "data/processed/arctic/replan"
    report_dir: str = "reports/replan"
    metrics: str = "metrics/replan.json"


#: Layout counts per kind (cluttered: 12 obstacles, sparse: a few, open: none).
LayoutKinds = dict[Literal["cluttered", "sparse", "open"], Annotated[Int, Field(ge=0, le=100)]]


class BenchmarkRandomParams(ParallelStageParams, PlannerStageParams):
    """Stage ``benchmark_random``: every method on instances of random layouts.

    Three disjoint seed ranges, one per role: every tuned parameter is chosen on
    the ``tuning`` split only (layouts from ``tuning_seed``); the ``validation`` split
    (from ``validation_seed``) is looked at sparingly while developing; the ``test``
    split (from ``test_seed``, ``test_kinds`` layouts) is run once, by the pipeline, for
    the published numbers.
    """

    split: Literal["tuning", "validation", "test"] = "test"
    tuning_seed: Int = Field(0, ge=0)
    validation_seed: Int = Field(5000, ge=0)
    #: 17000: a fresh test split after the NumPy objective and the polish's rounds and junction
    #: box were re-tuned (9000.. and 13000.., each run once for an earlier polish, are retired).
    test_seed: Int = Field(17000, ge=0)
    #: layouts per kind of the tuning and validation splits.
    kinds: LayoutKinds = {"cluttered": 2, "sparse": 2, "open": 2}
    #: layouts per kind of the test split (the same kinds, fresh seeds).
    test_kinds: LayoutKinds = {"cluttered": 2, "sparse": 2, "open": 2}
    instances_per_layout: Int = Field(1, ge=1, le=1000)
    n_test_points: Int = Field(35, ge=1, le=5000)
    n_measurements: Int = Field(60, ge=2, le=5000)
    min_separation: Float = Field(1.0, ge=0)
    methods: list[MethodName] = Field(["hierarchical", "hierarchical_coupled", "hierarchical_polish", "graph",
                                       "direct_ipopt", "cmaes", "direct_ipopt_warm", "cmaes_warm",
                                       "hierarchical_no_allocation", "hierarchical_no_pruning",
                                       "hierarchical_no_graph"], min_length=1)
    #: run only when their package is importable (sgptools: pip install -e ".[peers]").
    optional_methods: list[MethodName] = ["sgptools"]
    out_dir: str = "data/processed/random"
    report_dir: str = "reports/random"
    metrics: str = "metrics/benchmark_random.json"

    @model_validator(mode="after")
    def _disjoint(self):
        if sum(self.kinds.values()) < 1 or sum(self.test_kinds.values()) < 1:
            raise ValueError("kinds and test_kinds must each ask for at least one layout")
        span = 100 * 3
        seeds = {"tuning_seed": self.tuning_seed, "validation_seed": self.validation_seed,
                 "test_seed": self.test_seed}
        names = list(seeds)
        for i, a in enumerate(names):
            for b in names[i + 1:]:
                if abs(seeds[a] - seeds[b]) < span:
                    raise ValueError(f"{a} and {b} must be >= {span} apart (disjoint layout seeds)")
        return self

    @model_validator(mode="after")
    def _scenario_bounds(self):
        from ..core.scenario import LIMITS

        check_rule(self.n_measurements <= LIMITS["n_measurements"], "n_measurements", self.n_measurements,
                   f"must be <= {LIMITS['n_measurements']} (the scenario schema's bound)")
        return self


class StatisticsParams(StrictModel):
    """Paired comparisons in every benchmark table (:mod:`pipeline.experiments.stats`)."""

    #: bootstrap resamples of the pairs per interval.
    n_boot: Int = Field(2000, ge=100, le=1_000_000)
    #: coverage of every interval.
    level: Float = Field(0.95, gt=0, lt=1)
    #: seed of the bootstrap draws.
    seed: Int = Field(0, ge=0)


ScalingAxis = Literal["vertices", "obstacles", "test_points", "measurements"]


class ScalingTargets(StrictModel):
    """The targets ``benchmark_scaling`` prints as met / missed."""

    #: the large maps: at these sizes every segment is refined (or retried to success), the route
    #: is never worse than graph-only and at least ``min_improvement`` below it in J.
    large: dict[ScalingAxis, Annotated[Int, Field(ge=1)]] = {"vertices": 150, "obstacles": 1000, "test_points": 2000}
    min_improvement: Float = Field(0.10, ge=0, lt=1)
    #: fitted exponent of the whole plan's CPU time against the size, at most.
    max_exponent: dict[ScalingAxis, Annotated[Float, Field(gt=0)]] = {"obstacles": 1.1, "test_points": 1.2}
    #: the graph stage on a roadmap of at least this many vertices returns a path within graph_time_s.
    graph_vertices: Int = Field(150, ge=2)
    graph_time_s: Float = Field(60.0, gt=0)


class BenchmarkScalingParams(ClusterStageParams, PlannerStageParams):
    """Stage ``benchmark_scaling``: runtime and peak memory of each hierarchical stage against
    roadmap vertices, obstacles, test points and measurements, each varied alone."""

    #: ``default``: the sizes of ``sizes`` (minutes); ``full``: those of ``full_sizes`` (the full
    #: ranges, 10-20 minutes on 2 cores, too long for dvc repro; measured times in docs/scaling.md).
    preset: Literal["default", "full"] = "default"
    sizes: dict[ScalingAxis, list[Annotated[Int, Field(ge=2, le=10_000)]]] = {
        "vertices": [11, 20, 30], "obstacles": [12, 30, 80], "test_points": [35, 150, 600],
        "measurements": [60, 150, 400]}
    full_sizes: dict[ScalingAxis, list[Annotated[Int, Field(ge=2, le=10_000)]]] = {
        "vertices": [11, 25, 50, 100, 150, 200], "obstacles": [12, 100, 300, 1000, 2000, 5000],
        "test_points": [35, 100, 300, 1000, 2000], "measurements": [60, 120, 250, 500, 1000]}
    #: seeds per size (instances scaling_..._s<seed>, seeds seed, seed + 1, ...): a few per point,
    #: so that each size's median and each fitted exponent rest on more than one map.
    n_seeds: Int = Field(3, ge=1, le=100)
    seed: Int = Field(0, ge=0)
    out_dir: str = "data/processed/scaling"
    report_dir: str = "reports/scaling"
    metrics: str = "metrics/benchmark_scaling.json"
    #: planner params for this stage only: one process per plan (the stage runs plans in
    #: parallel), and a graph-stage limit that keeps the default run within minutes.
    overrides: dict[str, Any] = {"graph": {"time_limit_s": 10.0}, "refinement": {"n_jobs": 1}}
    #: explored nodes of the graph-only search that gives ``J_graph`` where the plan's own
    #: full-budget search stopped early (outside the timed plan; null: none). A count, so that the
    #: reference, and the ratio J / J_graph, do not follow the machine's speed; 500,000 nodes give
    #: references at least as good as the former 60 s clock's on the full sizes' 50-200-vertex
    #: roadmaps on the 2-core machine of this change (docs/scaling.md).
    reference_node_limit: Optional[Int] = Field(500_000, ge=1)
    #: the reference search's wall-clock limit (s): a safety net behind the node limit.
    reference_time_limit_s: float = Field(900.0, gt=0.0)
    targets: ScalingTargets = ScalingTargets()

    def axis_sizes(self) -> dict[str, list[int]]:
        """The sizes of the selected ``preset``, per axis."""
        return dict(self.full_sizes if self.preset == "full" else self.sizes)


class ArcticLargeTargets(StrictModel):
    """The large Arctic case's targets (printed as met / missed)."""

    min_vertices: Int = Field(100, ge=2)
    min_test_points: Int = Field(200, ge=1)
    #: the hierarchical plan's wall time on this machine (s) and peak memory (MiB).
    max_plan_s: Float = Field(120.0, gt=0)
    max_memory_mb: Float = Field(4096.0, gt=0)


class ArcticLargeParams(PlannerStageParams):
    """Stage ``arctic_large``: Baffin Bay to the Beaufort Sea on the Natural Earth 10m coastline."""

    #: on by default (about 40 s on 2 cores); ``dvc exp run -S arctic_large.enabled=false`` skips it.
    enabled: bool = True
    seed: Int = Field(0, ge=0)
    #: EPSG:3573 (North Pole LAEA, centred on 100 W): the whole passage without the pole in the rectangle.
    frame: FrameParams = FrameParams(lat_min=66.0, lat_max=79.0, lon_min=-145.0, lon_max=-56.0, crs="EPSG:3573")
    obstacles: ObstacleParams = ObstacleParams(resolution="10m")
    #: start in Baffin Bay, goal in the Beaufort Sea.
    roadmap: RoadmapParams = RoadmapParams(start=(73.0, -66.0), goal=(71.5, -135.0), n_vertices=100,
                                           max_edge_length=4.0, max_extra_vertices=40)
    gp: GpFitParams = GpFitParams()
    importance: ImportanceParams = ImportanceParams(
        points=[("Baffin Bay", 73.0, -66.0, 200.0, 0.6), ("Lancaster Sound", 74.2, -84.0, 150.0, 1.0),
                ("Barrow Strait", 74.4, -95.0, 150.0, 1.0), ("Viscount Melville Sound", 74.0, -106.0, 200.0, 0.8),
                ("M'Clintock Channel", 71.8, -102.0, 150.0, 0.6), ("Amundsen Gulf", 70.6, -122.0, 150.0, 0.8),
                ("Beaufort Sea", 71.5, -135.0, 250.0, 0.8)],
        n_test_points=200)
    scenario: ScenarioAssemblyParams = ScenarioAssemblyParams(name="arctic_large", budget_factor=1.3)
    #: underway sampling: one measurement every this many km along the route.
    measurement_spacing_km: Float = Field(25.0, gt=0)
    #: the normalised sea-ice field the GP is fitted on (the arctic_ingest stage's output).
    field: str = "data/processed/arctic/cases/summer/seaice.nc"
    #: planned in turn, each timed alone: the paper's method and the coupled variant.
    methods: list[MethodName] = Field(default_factory=lambda: ["hierarchical", "hierarchical_coupled"], min_length=1)
    #: planner params for this stage only.
    overrides: dict[str, Any] = {"graph": {"time_limit_s": 30.0}}
    out_dir: str = "data/processed/arctic_large"
    metrics: str = "metrics/arctic_large.json"
    targets: ArcticLargeTargets = ArcticLargeTargets()


class Params(PlannerParams):
    """The whole of params.yaml: the planner sections plus every stage's section."""

    @model_validator(mode="after")
    def _cases_and_settings_exist(self):
        """Every stage that names a case or a setting names one of ``arctic.cases`` / ``arctic.settings``."""
        from ..core.schema import did_you_mean

        cases, settings = self.arctic.cases, self.arctic.settings
        bad = []
        for where, name, known, what in (
                ("arctic_plan.baseline_case", self.arctic_plan.baseline_case, cases, "arctic.cases"),
                ("arctic_plan.baseline_setting", self.arctic_plan.baseline_setting, settings, "arctic.settings"),
                ("arctic_sweep.case", self.arctic_sweep.case, cases, "arctic.cases"),
                ("arctic_sweep.setting", self.arctic_sweep.setting, settings, "arctic.settings"),
                ("arctic_ice.case", self.arctic_ice.case, cases, "arctic.cases"),
                ("arctic_ice.setting", self.arctic_ice.setting, settings, "arctic.settings"),
                ("arctic_summary.target_case", self.arctic_summary.target_case, cases, "arctic.cases")):
            if name not in known:
                guess = did_you_mean(name, known)
                hint = f"; did you mean {guess!r}?" if guess else ""
                bad.append(f"{where} = {name!r} is not one of {what} {sorted(known)}{hint}")
        if bad:
            # every stage that names a missing case at once: renaming the cases is one edit, not one per run
            raise ValueError("; ".join(bad))
        return self

    #: null: $PIPELINE_DATA_DIR, else ../shared/data beside the project.
    data_dir: Optional[str] = None
    benchmark_synthetic: BenchmarkSyntheticParams = BenchmarkSyntheticParams()
    benchmark_random: BenchmarkRandomParams = BenchmarkRandomParams()
    statistics: StatisticsParams = StatisticsParams()
    arctic: ArcticParams = ArcticParams()
    arctic_plan: ArcticPlanParams = ArcticPlanParams()
    arctic_summary: ArcticSummaryParams = ArcticSummaryParams()
    arctic_sweep: ArcticSweepParams = ArcticSweepParams()
    report: ReportParams = ReportParams()
    vessel: VesselParams = VesselParams()
    arctic_ice: ArcticIceParams = ArcticIceParams()
    replan: ReplanParams = ReplanParams()
    benchmark_scaling: BenchmarkScalingParams = BenchmarkScalingParams()
    arctic_large: ArcticLargeParams = ArcticLargeParams()


def _override_sections() -> tuple[str, ...]:
    """The sections whose ``overrides`` are planner params to validate at load time: every
    :class:`PlannerStageParams` section of :class:`Params`."""
    return tuple(name for name, f in Params.model_fields.items()
                 if isinstance(f.annotation, type) and issubclass(f.annotation, PlannerStageParams))


def _yaml_mapping(path: Path) -> dict:
    """The parsed params file (:func:`pipeline.core.schema.load_yaml`: UTF-8, YAML 1.2 numbers,
    no duplicate keys or aliases) as a mapping of sections."""
    try:
        user = load_yaml(path, "params file")
    except ValueError as exc:
        raise ParamsError(str(exc)) from None
    except OSError as exc:
        raise ParamsError(f"params file {path} cannot be read: {exc.strerror}") from None
    if user is None:
        return {}
    if not isinstance(user, dict):
        raise ParamsError(f"params file {path} must hold a mapping of sections, got {type(user).__name__}")
    return user


def params_from_dict(d: dict, source: str = "params") -> Params:
    """Validate a parsed params mapping into :class:`Params` (keys left out take the defaults)."""
    try:
        params = Params.model_validate(d or {})
    except ValidationError as exc:
        raise ParamsError(describe_validation_error(exc, source, Params).split("\n")[0]) from None
    for sec in _override_sections():
        ov = getattr(params, sec).overrides
        try:
            params.with_overrides(ov)
        except ValidationError as exc:
            msg = describe_validation_error(exc, source, PlannerParams).split("\n")[0]
            raise ParamsError(msg.replace(f"{source}: ", f"{source}: {sec}.overrides.", 1)) from None
    return params


def load_params(path: str | Path | None = None) -> Params:
    """Read and validate params.yaml (default: the project's)."""
    path = Path(path) if path is not None else PROJECT_ROOT / "params.yaml"
    return params_from_dict(_yaml_mapping(path), source=path.name if path.parent == PROJECT_ROOT else str(path))


def data_dir(params: Params) -> Path:
    """The shared data directory: ``arctic.data_dir``, else ``data_dir``, else
    ``$PIPELINE_DATA_DIR``, else ``../shared/data`` beside the project root."""
    return resolve_data_dir(params.arctic.data_dir or params.data_dir)


class RestrictedParams:
    """A read-only view of :class:`Params` that refuses keys a stage did not declare.

    ``allowed`` holds dotted keys (``"graph"``, ``"arctic.frame"``,
    ``"arctic.ingest.source"``); reading a key outside them (or outside their
    ancestors' paths to them) raises :class:`ParamsError`, so a stage cannot
    read a params key that ``dvc.yaml`` does not list for it.
    """

    __slots__ = ("_obj", "_allowed", "_prefix", "_stage")

    def __init__(self, obj, allowed, prefix: str = "", stage: str = ""):
        object.__setattr__(self, "_obj", obj)
        object.__setattr__(self, "_allowed", frozenset(allowed))
        object.__setattr__(self, "_prefix", prefix)
        object.__setattr__(self, "_stage", stage)

    def __getattr__(self, name: str):
        if isinstance(self._obj, dict):
            raise AttributeError(name)
        return self._child(name, getattr(self._obj, name))

    def _child(self, name: str, value):
        key = f"{self._prefix}{name}"
        if key in self._allowed or any(key.startswith(a + ".") for a in self._allowed):
            return value
        if any(a.startswith(key + ".") for a in self._allowed):
            return RestrictedParams(value, self._allowed, key + ".", self._stage)
        if name in ("planner", "with_overrides") and all(k in self._allowed for k in PlannerParams.model_fields):
            return value
        raise ParamsError(f"stage {self._stage!r} reads params key '{key}' that it does not declare")

    # a mapping section (``arctic.cases``) is read entry by entry: ``cases["april"]``
    def __getitem__(self, name: str):
        return self._child(name, self._obj[name])

    def __contains__(self, name) -> bool:
        return name in self._obj

    def __setattr__(self, name, value):
        raise AttributeError("params are read-only")


def restrict(params: Params, allowed, stage: str) -> RestrictedParams:
    """``params`` as seen by ``stage``, which declared the keys ``allowed``."""
    return RestrictedParams(params, allowed, "", stage)
