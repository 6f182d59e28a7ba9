# Parameters of every stage, validated at load time (unknown keys, wrong types,
# out-of-range values and unknown choices are errors). The typed models with
# the meaning of every key are the source of the defaults:
#   planners: pipeline/planning/params.py   arctic: pipeline/arctic/params.py
#   stage sections: pipeline/stages/params.py
# This file repeats every default (a test checks that they agree).
seed: 0
data_dir: null            # null: $PIPELINE_DATA_DIR, else ../shared/data

graph:                    # stage (i): globally optimal graph path
  method: bnb             # bnb (branch-and-bound: beam-search incumbent, then depth first; anytime) | bnb_dfs (depth first) | miqp (cvxpy + SCIP)
  time_limit_s: 60.0
  node_limit: 40000       # search nodes at most (same path on any machine; the clock is a safety net); null: only the time limit
  snap_tol: 1.0e-6
  budget_fraction: 0.8    # graph stage plans within 0.8 B; allocation/refinement use all of B (paper: 1.0)

# stage (ii) budget allocation, stage (iii) refinement, and the two spline baselines
# (meanings: pipeline/planning/params.py)
allocation:
  eps_rel: 0.01
  alpha: 10.0
  max_iter: 500
  mode: nlp               # nlp (the paper's) | edge_length (budget split by edge length: an ablation)
  max_stretch: null       # an edge's budget at most this x its length (null: no cap)
refinement:
  degree: 3
  n_control: 5
  samples: proportional
  sample_fraction: 1.0
  n_samples: 20
  n_min_samples: 4
  n_max_samples: 8
  n_obs: 40
  n_length: 200
  clearance: 0.001
  collision_retries: 2     # collision retries of a segment solve, each with the clearance x retry_clearance_factor
  retry_clearance_factor: 3.0   # collision retry: clearance x this (10 before; benchmarks/tune_clearance.md)
  lse_sharpness: 30.0
  polygon_form: lse
  obstacle_form: softmin
  softmin_sharpness: 300.0
  backend: composed
  length_form: energy
  length_rtol: 1.0e-07
  min_slack: 1.0e-06
  hessian: limited-memory
  lbfgs_history: 4
  mu_strategy: adaptive   # IPOPT barrier strategy of a segment solve (monotone | adaptive)
  mu_init: 0.1            # IPOPT's initial barrier parameter
  mu_oracle: loqo         # IPOPT's adaptive barrier oracle (quality-function | probing | loqo)
  tol: 1.0e-04
  max_iter: 200
  n_jobs: 1
  prune: true
  time_limit_s: null      # wall-clock limit of the refinement (s); null: none
  retry_obs_factor: 2
  bent_retries: 1
  shorter_retry: 1
  rescale_retries: 1       # an over-length attempt retried from its own solution, bound x (budget/length)^2 (0: off)
  redistribute_rounds: 3
  redistribute_backtrack: 0.0  # after a rejected round the next offers this fraction of it (0: stop; see docs/benchmarks.md)
  redistribute_min_fraction: 0.005
  redistribute_warm: true # re-solves start from the segment's last IPOPT primal-dual point
  resolve_fine_first: true  # a re-solve of a segment whose last solve needed a retry starts at the finer obstacle check
  redistribute_cold_retries: false  # a failed redistribution re-solve keeps its curve (true: also the cold shorter-bound retry)
  redistribute_min_share: 0.05  # re-solve only segments whose share >= this fraction of their length
  redistribute_inactive_tol: 0.1  # a segment whose length multiplier <= this x the largest gets no share (null: all receive)
  redistribute_weights: multiplier  # shares in proportion to allocations (or "multiplier": x length multipliers)
  redistribute_straight: underway  # also to segments left straight (never | underway: when samples follow length | always)
  graph_safeguard: true
  budget_ladder: 3.0       # B >= 3x the graph path's length: also plan for B/2, keep the lower J (null: off)
  budget_ladder_rungs: 4   # at most 4 rungs below B; beyond, skip to the 4 nearest the graph path's length
  graph_safeguard_node_limit: 20000   # its full-budget graph search's node limit (null: graph.node_limit)
  graph_safeguard_time_limit_s: 60.0  # ... and wall-clock safety net (null: graph.time_limit_s)
  fallback_fraction_retries: 1   # on a fallback to the graph route, plan again with graph.budget_fraction halfway to 1 (0: off)
  extra_control_per_slack: 0.0
  max_control: 5
  near_lengthscales: 5.0
  max_kept_obstacles: 128   # obstacles per segment NLP at most; beyond it an edge-frame corridor (null: the ellipse alone)
  cond_slots: 32
coupled:                  # hierarchical_coupled sweeps
  max_sweeps: 2
  rel_tol: 0.005
  n_max_samples: 16
  max_iter: 200
  redistribute_straight: never   # the refinement the sweeps start from keeps the unused budget for them
polish:                   # hierarchical_polish joint NLP
  n_samples: 60           # objective samples, at most n_measurements (then J is the evaluator's own)
  margin: 0.3
  unused_share: 2.0       # a segment may also take 2x its share of the unused budget
  max_growth: 1.0         # ... of at most 1x the route's length per round (null: all)
  max_iter: 150           # 40: as good on the tuning split, worse on large maps (benchmarks/tune_polish_iters.md)
  tol: 1.0e-04
  attempts: 3             # collision: clearance x refinement.retry_clearance_factor; colliding segments: samples x retry_obs_factor
  start: hierarchical     # polish the hierarchical route (coupled: the hierarchical_coupled one)
  free_junctions: true    # the path's inner vertices move, within junction_step lengthscales
  junction_step: 3.0      # chosen with rounds on the tuning split (benchmarks/tune_polish_rounds.md)
  control_spacing: 1.0    # one control interval per lengthscale of segment length ...
  max_control: 12         # ... at most this many control points per segment
  rounds: 4               # re-prune and re-solve while J drops by rel_tol
  rel_tol: 0.01
  bound: budget           # energy bounds' sum <= budget left (start: warm start's, rescaled)
  density_noise: true     # noise x n_samples / n_measurements
  redistribute_rounds: 1  # redistribution rounds before the polish (null: refinement's)
  warm_retry: true        # collision retries start from the colliding solution
  obs_spacing: 0.5        # obstacle samples: doubled until <= 0.5 x the kept obstacles' median width apart
  cap_retry: true         # an attempt stopped at max_iter over a segment's margin is continued
  graph_start: true       # also polish the graph route when it beats the refined start; keep the better
  backtrack: 4            # a round whose attempts all fail: halvings from their points toward the warm start (0: off)
  iterate_step: 0         # ... and every k-th IPOPT iterate of those attempts, checked the same way (0: off)
sgptools:                 # optional peer: pip install -e ".[peers]"
  num_waypoints: 15
  sampling_rate: 20
  max_steps: 500
  seed: 0
  constraint_weight: 100.0
direct_ipopt:
  n_control: 14
  degree: 3
  max_iter: 1000
  n_samples: null
  n_obs: 200
  n_length: 600
  clearance: 0.025
  lse_sharpness: 30.0
  polygon_form: lse
  length_form: energy
  length_rtol: 1.0e-07
  hessian: limited-memory
  backend: mx
  tol: 1.0e-06
  obstacle_form: softmin    # one smooth-minimum row per obstacle, as the refinement
  softmin_sharpness: 300.0
  prune: true               # only obstacles that may meet the start-goal ellipse E(s, g, B)
  time_limit_s: 60.0        # IPOPT max_wall_time; a hit is reported in the route's status
  max_nlp_gb: null          # refuse NLPs estimated above this (GiB); null: available memory
  start: straight           # initial guess: straight start->goal line (the paper's) | graph (the graph route)
  anytime_every: 5          # check every 5th IPOPT iterate for the anytime record (0: final only)
cmaes:
  n_control: 14
  degree: 3
  max_iter: 1000
  popsize: null
  sigma0: 0.3
  n_dense: 400
  penalty: 1000.0
  clearance: 0.025
  prune: true               # as direct_ipopt
  time_limit_s: 60.0        # wall-clock cap of the CMA-ES loop
  start: straight           # initial mean: straight start->goal line | graph (the graph route)
  sigma0_rel: null          # step size / domain diagonal (replaces sigma0); null: sigma0 in planning units
  restarts: 0               # IPOP restarts (population doubled each) while evaluations remain
  max_evals: null           # cap on evaluations over all runs; null: max_iter per run alone
# the warm-started baselines (methods direct_ipopt_warm, cmaes_warm): the same keys as
# direct_ipopt / cmaes, their own values; capped by iterations / evaluations, wall time
# only as a safety net (so results do not depend on the machine)
direct_ipopt_warm:
  n_control: 28            # chosen on the tuning split (benchmarks/tune_baselines.md)
  degree: 3
  max_iter: 1000
  n_samples: null
  n_obs: 200
  n_length: 600
  clearance: 0.025
  lse_sharpness: 30.0
  polygon_form: lse
  length_form: energy
  length_rtol: 1.0e-07
  hessian: limited-memory
  backend: mx
  obstacle_form: softmin
  softmin_sharpness: 300.0
  prune: true
  time_limit_s: 300.0
  tol: 1.0e-06
  max_nlp_gb: null
  start: graph
  anytime_every: 5
cmaes_warm:
  n_control: 14
  degree: 3
  max_iter: 1000
  popsize: null
  sigma0: 0.3
  n_dense: 400
  penalty: 1000.0
  clearance: 0.025
  prune: true
  time_limit_s: 300.0
  start: graph
  sigma0_rel: 0.02
  restarts: 2
  max_evals: 6000

benchmark_synthetic:
  map: data/scenarios/synthetic_cluttered.yaml
  n_instances: 6            # instances of the default run (each runs every method; about 4 min on 2 cores)
  seed: 0
  n_test_points: 35
  n_measurements: 60
  min_separation: 1.0
  methods: [hierarchical, hierarchical_coupled, hierarchical_polish, graph, direct_ipopt, cmaes,
            direct_ipopt_warm, cmaes_warm]   # the ablations run in benchmark_random
  n_jobs: 2
  backend: processes       # processes (worker processes here) | dask (needs 'distributed')
  scheduler: null          # dask scheduler address; null: a local cluster
  out_dir: data/processed/synthetic
  report_dir: reports/synthetic
  metrics: metrics/benchmark_synthetic.json
  figure_instance: 0
  direct_candidates: 2
  speedup_targets: {direct_ipopt: 10.0, cmaes: 20.0}
  overrides: {}            # planner params for this stage only

benchmark_random:         # random layouts; three disjoint seed ranges, one per role
  split: test             # tuning: choose parameters | validation: look sparingly | test: run once (dvc repro)
  tuning_seed: 0          # tuning layouts: seeds 0.., 100.., 200.. (per kind)
  validation_seed: 5000   # validation layouts: seeds 5000.., 5100.., 5200..
  test_seed: 17000        # test layouts: seeds 17000.., 17100.., 17200.. (9000.., 13000..: earlier test splits, retired)
  kinds: {cluttered: 2, sparse: 2, open: 2}        # layouts per kind (tuning, validation)
  test_kinds: {cluttered: 2, sparse: 2, open: 2}   # layouts per kind (test); more: a longer run
  instances_per_layout: 1
  n_test_points: 35
  n_measurements: 60
  min_separation: 1.0
  methods: [hierarchical, hierarchical_coupled, hierarchical_polish, graph, direct_ipopt, cmaes,
            direct_ipopt_warm, cmaes_warm, hierarchical_no_allocation, hierarchical_no_pruning,
            hierarchical_no_graph]
  optional_methods: [sgptools]
  n_jobs: 2
  backend: processes
  out_dir: data/processed/random
  report_dir: reports/random
  metrics: metrics/benchmark_random.json
  overrides: {}

statistics:                # paired comparisons in the benchmark tables (pipeline/experiments/stats.py)
  n_boot: 2000              # bootstrap resamples per interval
  level: 0.95               # interval coverage
  seed: 0                   # seed of the bootstrap draws

benchmark_scaling:        # cost of each hierarchical stage against one size varied at a time
  preset: default         # default: sizes (a few min); full: full_sizes (45-65 min on 2 cores with 3 seeds)
  sizes: {vertices: [11, 20, 30], obstacles: [12, 30, 80], test_points: [35, 150, 600], measurements: [60, 150, 400]}
  full_sizes:
    vertices: [11, 25, 50, 100, 150, 200]
    obstacles: [12, 100, 300, 1000, 2000, 5000]
    test_points: [35, 100, 300, 1000, 2000]
    measurements: [60, 120, 250, 500, 1000]
  n_seeds: 3              # seeds per size: each row a median of 3 maps, each exponent fitted to all
  seed: 0
  n_jobs: 2
  backend: processes      # processes | dask (scheduler: a dask.distributed address; null: a local cluster)
  scheduler: null
  out_dir: data/processed/scaling
  report_dir: reports/scaling
  metrics: metrics/benchmark_scaling.json
  overrides: {graph: {time_limit_s: 10.0}, refinement: {n_jobs: 1}}
  reference_node_limit: 500000  # explored nodes of the graph-only search for J_graph where the plan's own stopped early
  reference_time_limit_s: 900.0  # its wall-clock limit: a safety net behind the node count
  targets:
    large: {vertices: 150, obstacles: 1000, test_points: 2000}
    min_improvement: 0.1
    max_exponent: {obstacles: 1.1, test_points: 1.2}
    graph_vertices: 150
    graph_time_s: 60.0

arctic_large:             # Baffin Bay to the Beaufort Sea, Natural Earth 10m (about 40 s; off: dvc exp run -S arctic_large.enabled=false)
  enabled: true
  seed: 0
  frame: {lat_min: 66.0, lat_max: 79.0, lon_min: -145.0, lon_max: -56.0, crs: 'EPSG:3573', scale: 100000.0, grid_spacing: 0.25}
  obstacles:
    cartopy_dir: null
    resolution: 10m
    simplify_tol: 0.075
    buffer_factors: [1.0, 1.25, 1.5, 2.0, 3.0]
    small_islands: hull
    small_island_area: 0.05
  roadmap:
    start: [73.0, -66.0]
    goal: [71.5, -135.0]
    scheme: geodesic
    n_vertices: 100
    spacing: 2.0
    clearance: 0.1
    candidate_spacing: 0.1
    corridor_factor: 1.6
    max_edge_length: 4.0
    detour_factor: 1.3
    max_extra_vertices: 40
    prune_off_path: true
  gp: {n_points: 1000, n_restarts: 2}
  importance:
    raster: null
    variable: null
    floor: 0.05
    points:
    - [Baffin Bay, 73.0, -66.0, 200.0, 0.6]
    - [Lancaster Sound, 74.2, -84.0, 150.0, 1.0]
    - [Barrow Strait, 74.4, -95.0, 150.0, 1.0]
    - [Viscount Melville Sound, 74.0, -106.0, 200.0, 0.8]
    - [M'Clintock Channel, 71.8, -102.0, 150.0, 0.6]
    - [Amundsen Gulf, 70.6, -122.0, 150.0, 0.8]
    - [Beaufort Sea, 71.5, -135.0, 250.0, 0.8]
    n_test_points: 200
  scenario: {name: arctic_large, budget_factor: 1.3}
  measurement_spacing_km: 25.0
  field: data/processed/arctic/cases/summer/seaice.nc
  methods: [hierarchical, hierarchical_coupled]   # each planned and timed alone
  overrides:
    graph: {time_limit_s: 30.0}
  out_dir: data/processed/arctic_large
  metrics: metrics/arctic_large.json
  targets: {min_vertices: 100, min_test_points: 200, max_plan_s: 120.0, max_memory_mb: 4096.0}

arctic:                    # the Arctic chain (pipeline/arctic/params.py)
  data_dir: null
  out_dir: data/processed/arctic       # shared outputs; each case's in cases/<case>/
  metrics_dir: metrics/arctic
  seed: 0
  era5:
    dataset: reanalysis-era5-single-levels
    dates: ['2024-08-20', '2024-08-20']
    times: ['12:00']
    download_dir: data/raw/era5
  frame: {lat_min: 67.0, lat_max: 80.0, lon_min: -130.0, lon_max: -60.0, crs: 'EPSG:3413', scale: 100000.0, grid_spacing: 0.25}
  obstacles:
    cartopy_dir: null
    resolution: 50m
    simplify_tol: 0.075
    buffer_factors: [1.0, 1.25, 1.5, 2.0, 3.0]
    small_islands: hull
    small_island_area: 0.05
  roadmap:
    start: [74.3, -80.0]
    goal: [70.8, -124.0]
    scheme: geodesic
    n_vertices: 30
    spacing: 2.0
    clearance: 0.1
    candidate_spacing: 0.1
    corridor_factor: 1.6
    max_edge_length: 5.0
    detour_factor: 1.3
    max_extra_vertices: 15
    prune_off_path: true
  gp: {n_points: 1000, n_restarts: 2}
  importance:
    raster: null
    variable: null
    floor: 0.05
    points:
    - [Lancaster Sound, 74.2, -84.0, 150.0, 1.0]
    - [Barrow Strait, 74.4, -95.0, 150.0, 1.0]
    - [Viscount Melville Sound, 74.0, -106.0, 200.0, 0.8]
    - [M'Clintock Channel, 71.8, -102.0, 150.0, 0.6]
    - [Amundsen Gulf, 70.6, -122.0, 150.0, 0.8]
    n_test_points: 30
  objective: {n_nodes: 150}           # weighted_variance: quadrature nodes over the water cells
  scenario: {name: arctic_caa, budget_factor: 1.5}
  cases:                    # one entry per season of real ice; DVC runs the per-case stages once each
    summer:
      label: 'summer: NSIDC-0081, 2024-08-20'
      kind: observations
      ingest: {source: preset, preset: nsidc0081_2024-08-20, input: null, variable: null, date: null, layout: null}
    winter:
      label: 'winter: G02202 CDR, 2021-12-31'
      kind: observations
      ingest: {source: preset, preset: g02202_2021-12-31, input: null, variable: null, date: null, layout: null}
    april:
      label: 'April: CMIP6 CanESM5 ssp245, 2020-04'
      kind: model output
      ingest: {source: preset, preset: cmip6_2020-04, input: null, variable: null, date: null, layout: null}
  settings:                 # sampling model and objective every case is planned with
    paper:
      n_measurements: 60
      measurement_spacing: null
      objective: trace
      label: 60 measurements, trace at the test points (the paper's)
    underway:
      n_measurements: null
      measurement_spacing: 0.25       # planning units: one measurement every 25 km
      objective: weighted_variance
      label: underway every 25 km, importance-weighted variance of the map

arctic_plan:                # every method on each case and setting, each route sailed n_cruises times
  methods: [hierarchical, hierarchical_coupled, graph]   # + hierarchical_polish: about 2 min more per case
  baselines: [direct_ipopt_warm, cmaes_warm]   # on baseline_case with baseline_setting only
  baseline_case: april
  baseline_setting: paper
  budgets: [40.0, 65.0]     # planning units (100 km): the paper's 4,000 and 6,500 km
  n_cruises: 30             # noise seeds noise_seed .. noise_seed + n_cruises - 1
  noise_seed: 0
  n_boot: 2000              # bootstrap resamples of the intervals
  n_jobs: 2
  backend: processes
  out_dir: data/processed/arctic/plans
  report_dir: reports/arctic
  metrics_dir: metrics/arctic/plans
  # the composed NLP (cached SX pieces) keeps direct IPOPT over all 341 pieces small; the
  # baselines start from the graph route and stop at an iteration / evaluation cap (the wall
  # caps are a safety net only, so the routes do not depend on the machine's speed); the
  # polish starts from the coupled route here (never worse than hierarchical_coupled)
  overrides:
    direct_ipopt_warm: {backend: composed, max_iter: 150, time_limit_s: 1800.0}
    cmaes_warm: {max_evals: 1500, time_limit_s: 1800.0}
    polish: {start: coupled, iterate_step: 10}
  departure: '2024-08-20T00:00:00Z'   # cruise-plan ETAs (ship speed: vessel.speed_knots)

arctic_summary:             # one table and figure across the cases; the Arctic targets
  report_dir: reports/arctic/summary
  metrics: metrics/arctic/summary.json
  target_case: april
  min_below_graph: 0.15
  min_below_prior: 0.25

arctic_sweep:               # hierarchical and graph on one case and setting over more budgets
  case: april
  setting: paper
  methods: [hierarchical, graph]
  budgets: [25.0, 35.0, 45.0, 55.0, 65.0, 75.0]
  n_jobs: 2
  backend: processes
  scheduler: null
  out_dir: data/processed/arctic/sweep
  report_dir: reports/arctic_sweep
  metrics: metrics/arctic_sweep.json
  overrides: {}

report:                     # reports/report.md and .html, docs/results.md, from the stages' outputs
  out_md: reports/report.md
  out_html: reports/report.html
  results_md: docs/results.md
  metrics: metrics/report.json
  # the long test split of benchmark_random (60 instances), run once by hand, not by dvc repro:
  #   python -m pipeline stage benchmark_random --params benchmarks/long_test_split.yaml
  long_benchmark_metrics: metrics/benchmark_random_long.json
  long_benchmark_report_dir: reports/random_long
  # the full sizes of benchmark_scaling (10-20 min), run once by hand:
  #   python -m pipeline stage benchmark_scaling --params benchmarks/scaling_full.yaml
  full_scaling_metrics: metrics/benchmark_scaling_full.json

vessel:                    # the ship (pipeline/arctic/params.py VesselParams)
  max_concentration: 0.7   # highest sea-ice concentration it may enter; null when ice_class is given
  ice_class: null          # PC1..PC7 -> limit from a simplified table (IACS UR I1 / POLARIS-style)
  buffer_km: 10.0          # safety buffer around no-go ice
  speed_knots: 12.0        # cruising speed for ETAs
  name: Research vessel    # written into the route files (RTZ vesselName, GPX, KML)
  portside_xtd_nm: 0.5     # cross-track limits of every route leg (NM, < 10); the route files'
  starboard_xtd_nm: 0.5    #   legs stay within the smaller one of the verified route
  unknown_is_nogo: true    # cells of unknown concentration (pole hole, missing) are no-go

arctic_ice:                # ice-limited scenario and the with/without-ice comparison
  case: summer              # the case whose ice the vessel meets
  setting: paper
  budgets: [40.0, 65.0]    # planning units (100 km)
  methods: [hierarchical]
  ice_dir: data/processed/arctic/ice
  out_dir: data/processed/arctic/ice_routes
  report_dir: reports/arctic_ice
  metrics: metrics/arctic_ice_plan.json
  ice_metrics: metrics/arctic_ice.json

replan:                    # receding-horizon replanning at sea
  scenario: data/processed/arctic/ice/scenario_ice.yaml
  method: hierarchical
  stations_per_leg: 10
  refit: false
  refit_min_points: 20
  seed: 0
  connect_max_length: 5.0
  out_dir: data/processed/arctic/replan
  report_dir: reports/replan
  metrics: metrics/replan.json
