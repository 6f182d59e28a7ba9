stages:
  benchmark_synthetic:
    cmd: python -m pipeline stage benchmark_synthetic
    deps: [data/scenarios/synthetic_cluttered.yaml, pipeline/core, pipeline/planning, pipeline/experiments, pipeline/reporting,
      pipeline/__init__.py, pipeline/__main__.py, pipeline/cli.py, pipeline/stages/__init__.py, pipeline/stages/errors.py,
      pipeline/stages/params.py, pipeline/stages/benchmark_synthetic.py, pipeline/arctic/__init__.py, pipeline/arctic/params.py,
      pipeline/stages/resources.py]
    params: [seed, graph, allocation, refinement, coupled, polish, sgptools, direct_ipopt, cmaes, direct_ipopt_warm, cmaes_warm, benchmark_synthetic, statistics]
    outs: [data/processed/synthetic, reports/synthetic]
    metrics:
    - metrics/benchmark_synthetic.json: {cache: false}
    - metrics/resources/benchmark_synthetic.json: {cache: false}
  benchmark_random:
    cmd: python -m pipeline stage benchmark_random
    deps: [pipeline/core, pipeline/planning, pipeline/experiments, pipeline/reporting, pipeline/stages/__init__.py, pipeline/stages/errors.py,
      pipeline/stages/params.py, pipeline/stages/benchmark_random.py, pipeline/__init__.py, pipeline/__main__.py, pipeline/arctic/__init__.py,
      pipeline/arctic/params.py, pipeline/cli.py, pipeline/stages/resources.py]
    params: [seed, graph, allocation, refinement, coupled, polish, sgptools, direct_ipopt, cmaes, direct_ipopt_warm, cmaes_warm, benchmark_random, statistics]
    outs: [data/processed/random, reports/random]
    metrics:
    - metrics/benchmark_random.json: {cache: false}
    - metrics/resources/benchmark_random.json: {cache: false}
  benchmark_scaling:
    cmd: python -m pipeline stage benchmark_scaling
    deps: [pipeline/core, pipeline/planning, pipeline/experiments, pipeline/reporting, pipeline/stages/__init__.py, pipeline/stages/errors.py,
      pipeline/stages/params.py, pipeline/stages/benchmark_scaling.py, pipeline/__init__.py, pipeline/__main__.py, pipeline/arctic/__init__.py,
      pipeline/arctic/params.py, pipeline/cli.py, pipeline/stages/resources.py]
    params: [seed, graph, allocation, refinement, coupled, polish, sgptools, direct_ipopt, cmaes, direct_ipopt_warm, cmaes_warm, benchmark_scaling]
    outs: [data/processed/scaling, reports/scaling]
    metrics:
    - metrics/benchmark_scaling.json: {cache: false}
    - metrics/resources/benchmark_scaling.json: {cache: false}
  arctic_large:
    cmd: python -m pipeline stage arctic_large
    deps: [../shared/data/cartopy, data/processed/arctic/cases/summer/seaice.nc, pipeline/core, pipeline/planning, pipeline/arctic,
      pipeline/experiments, pipeline/__init__.py, pipeline/__main__.py, pipeline/cli.py, pipeline/stages/__init__.py,
      pipeline/stages/errors.py, pipeline/stages/params.py, pipeline/stages/arctic_large.py, pipeline/stages/resources.py]
    params: [seed, graph, allocation, refinement, coupled, polish, sgptools, direct_ipopt, cmaes, direct_ipopt_warm, cmaes_warm, data_dir, arctic.data_dir, arctic_large]
    outs: [data/processed/arctic_large]
    metrics:
    - metrics/arctic_large.json: {cache: false}
    - metrics/resources/arctic_large.json: {cache: false}
  arctic_era5:
    cmd: python -m pipeline stage arctic_era5
    deps:
    - pipeline/core
    - pipeline/arctic
    - pipeline/stages/arctic.py
    - pipeline/planning/__init__.py
    - pipeline/planning/params.py
    - pipeline/__init__.py
    - pipeline/__main__.py
    - pipeline/cli.py
    - pipeline/stages/__init__.py
    - pipeline/stages/errors.py
    - pipeline/stages/params.py
    - pipeline/stages/resources.py
    - pipeline/stages/arctic_paths.py
    params:
    - arctic.cases
    - arctic.era5
    - arctic.frame
    outs:
    - data/raw/era5: {persist: true}
    metrics:
    - metrics/resources/arctic_era5.json: {cache: false}
  arctic_frame:
    cmd: python -m pipeline stage arctic_frame
    deps:
    - pipeline/core
    - pipeline/arctic
    - pipeline/stages/arctic.py
    - pipeline/planning/__init__.py
    - pipeline/planning/params.py
    - pipeline/__init__.py
    - pipeline/__main__.py
    - pipeline/cli.py
    - pipeline/stages/__init__.py
    - pipeline/stages/errors.py
    - pipeline/stages/params.py
    - pipeline/stages/resources.py
    - pipeline/stages/arctic_paths.py
    params:
    - arctic.frame
    - arctic.out_dir
    outs:
    - data/processed/arctic/frame.json
    metrics:
    - metrics/resources/arctic_frame.json: {cache: false}
  arctic_obstacles:
    cmd: python -m pipeline stage arctic_obstacles
    deps:
    - data/processed/arctic/frame.json
    - ../shared/data/cartopy
    - pipeline/core
    - pipeline/arctic
    - pipeline/stages/arctic.py
    - pipeline/planning/__init__.py
    - pipeline/planning/params.py
    - pipeline/__init__.py
    - pipeline/__main__.py
    - pipeline/cli.py
    - pipeline/stages/__init__.py
    - pipeline/stages/errors.py
    - pipeline/stages/params.py
    - pipeline/stages/resources.py
    - pipeline/stages/arctic_paths.py
    params:
    - data_dir
    - arctic.data_dir
    - arctic.obstacles
    - arctic.out_dir
    - arctic.metrics_dir
    outs:
    - data/processed/arctic/obstacles.json
    - data/processed/arctic/obstacles.geojson
    - data/processed/arctic/land.geojson
    metrics:
    - metrics/arctic/obstacles.json: {cache: false}
    - metrics/resources/arctic_obstacles.json: {cache: false}
  arctic_roadmap:
    cmd: python -m pipeline stage arctic_roadmap
    deps:
    - data/processed/arctic/frame.json
    - data/processed/arctic/obstacles.json
    - ../shared/data/cartopy
    - pipeline/core
    - pipeline/arctic
    - pipeline/stages/arctic.py
    - pipeline/planning/__init__.py
    - pipeline/planning/params.py
    - pipeline/__init__.py
    - pipeline/__main__.py
    - pipeline/cli.py
    - pipeline/stages/__init__.py
    - pipeline/stages/errors.py
    - pipeline/stages/params.py
    - pipeline/stages/resources.py
    - pipeline/stages/arctic_paths.py
    params:
    - data_dir
    - arctic.data_dir
    - arctic.obstacles.cartopy_dir
    - arctic.obstacles.resolution
    - arctic.roadmap
    - arctic.seed
    - arctic.out_dir
    - arctic.metrics_dir
    outs:
    - data/processed/arctic/roadmap.json
    metrics:
    - metrics/arctic/roadmap.json: {cache: false}
    - metrics/resources/arctic_roadmap.json: {cache: false}
  arctic_importance:
    cmd: python -m pipeline stage arctic_importance
    deps:
    - data/processed/arctic/frame.json
    - data/processed/arctic/obstacles.json
    - data/processed/arctic/roadmap.json
    - pipeline/core
    - pipeline/arctic
    - pipeline/stages/arctic.py
    - pipeline/planning/__init__.py
    - pipeline/planning/params.py
    - pipeline/__init__.py
    - pipeline/__main__.py
    - pipeline/cli.py
    - pipeline/stages/__init__.py
    - pipeline/stages/errors.py
    - pipeline/stages/params.py
    - pipeline/stages/resources.py
    - pipeline/stages/arctic_paths.py
    params:
    - data_dir
    - arctic.data_dir
    - arctic.importance
    - arctic.objective
    - arctic.seed
    - arctic.out_dir
    outs:
    - data/processed/arctic/importance.nc
    - data/processed/arctic/test_points.json
    - data/processed/arctic/objective_nodes.json
    metrics:
    - metrics/resources/arctic_importance.json: {cache: false}
  arctic_ingest:
    foreach: ${arctic.cases}
    do:
      cmd: python -m pipeline stage arctic_ingest@${key}
      deps:
      - ../shared/data/seaice
      - data/raw/era5
      - pipeline/core
      - pipeline/arctic
      - pipeline/stages/arctic.py
      - pipeline/planning/__init__.py
      - pipeline/planning/params.py
      - pipeline/__init__.py
      - pipeline/__main__.py
      - pipeline/cli.py
      - pipeline/stages/__init__.py
      - pipeline/stages/errors.py
      - pipeline/stages/params.py
      - pipeline/stages/resources.py
      - pipeline/stages/arctic_paths.py
      params:
      - data_dir
      - arctic.data_dir
      - 'arctic.cases.${key}'
      - arctic.era5
      - arctic.out_dir
      - arctic.frame
      outs:
      - 'data/processed/arctic/cases/${key}/seaice.nc'
      metrics:
      - 'metrics/resources/arctic_ingest@${key}.json': {cache: false}
  arctic_truth:
    foreach: ${arctic.cases}
    do:
      cmd: python -m pipeline stage arctic_truth@${key}
      deps:
      - 'data/processed/arctic/cases/${key}/seaice.nc'
      - data/processed/arctic/frame.json
      - data/processed/arctic/obstacles.json
      - data/processed/arctic/roadmap.json
      - pipeline/core
      - pipeline/arctic
      - pipeline/stages/arctic.py
      - pipeline/planning/__init__.py
      - pipeline/planning/params.py
      - pipeline/__init__.py
      - pipeline/__main__.py
      - pipeline/cli.py
      - pipeline/stages/__init__.py
      - pipeline/stages/errors.py
      - pipeline/stages/params.py
      - pipeline/stages/resources.py
      - pipeline/stages/arctic_paths.py
      params:
      - arctic.out_dir
      outs:
      - 'data/processed/arctic/cases/${key}/truth.nc'
      metrics:
      - 'metrics/resources/arctic_truth@${key}.json': {cache: false}
  arctic_gp:
    foreach: ${arctic.cases}
    do:
      cmd: python -m pipeline stage arctic_gp@${key}
      deps:
      - 'data/processed/arctic/cases/${key}/seaice.nc'
      - data/processed/arctic/frame.json
      - data/processed/arctic/obstacles.json
      - pipeline/core
      - pipeline/arctic
      - pipeline/stages/arctic.py
      - pipeline/planning/__init__.py
      - pipeline/planning/params.py
      - pipeline/__init__.py
      - pipeline/__main__.py
      - pipeline/cli.py
      - pipeline/stages/__init__.py
      - pipeline/stages/errors.py
      - pipeline/stages/params.py
      - pipeline/stages/resources.py
      - pipeline/stages/arctic_paths.py
      params:
      - arctic.gp
      - arctic.seed
      - arctic.out_dir
      - arctic.metrics_dir
      metrics:
      - 'metrics/arctic/gp/${key}.json': {cache: false}
      - 'metrics/resources/arctic_gp@${key}.json': {cache: false}
  arctic_scenario:
    foreach: ${arctic.cases}
    do:
      cmd: python -m pipeline stage arctic_scenario@${key}
      deps:
      - data/processed/arctic/frame.json
      - data/processed/arctic/obstacles.json
      - data/processed/arctic/roadmap.json
      - data/processed/arctic/test_points.json
      - data/processed/arctic/objective_nodes.json
      - 'data/processed/arctic/cases/${key}/truth.nc'
      - 'metrics/arctic/gp/${key}.json'
      - pipeline/core
      - pipeline/arctic
      - pipeline/stages/arctic.py
      - pipeline/planning/__init__.py
      - pipeline/planning/params.py
      - pipeline/__init__.py
      - pipeline/__main__.py
      - pipeline/cli.py
      - pipeline/stages/__init__.py
      - pipeline/stages/errors.py
      - pipeline/stages/params.py
      - pipeline/stages/resources.py
      - pipeline/stages/arctic_paths.py
      params:
      - 'arctic.cases.${key}'
      - arctic.settings
      - arctic.scenario
      - arctic.frame
      - arctic.roadmap.start
      - arctic.roadmap.goal
      - arctic.out_dir
      - arctic.metrics_dir
      outs:
      - 'data/processed/arctic/cases/${key}/scenarios'
      metrics:
      - 'metrics/arctic/scenarios/${key}.json': {cache: false}
      - 'metrics/resources/arctic_scenario@${key}.json': {cache: false}
  arctic_plan:
    foreach: ${arctic.cases}
    do:
      cmd: python -m pipeline stage arctic_plan@${key}
      deps:
      - 'data/processed/arctic/cases/${key}/scenarios'
      - 'data/processed/arctic/cases/${key}/truth.nc'
      - data/processed/arctic/importance.nc
      - data/processed/arctic/test_points.json
      - data/processed/arctic/land.geojson
      - ../shared/data/cartopy
      - pipeline/core
      - pipeline/planning
      - pipeline/experiments
      - pipeline/reporting
      - pipeline/arctic/__init__.py
      - pipeline/arctic/params.py
      - pipeline/__init__.py
      - pipeline/__main__.py
      - pipeline/cli.py
      - pipeline/stages/__init__.py
      - pipeline/stages/errors.py
      - pipeline/stages/params.py
      - pipeline/stages/resources.py
      - pipeline/stages/arctic_paths.py
      - pipeline/stages/arctic_plan.py
      params:
      - seed
      - graph
      - allocation
      - refinement
      - coupled
      - polish
      - sgptools
      - direct_ipopt
      - cmaes
      - direct_ipopt_warm
      - cmaes_warm
      - data_dir
      - arctic.data_dir
      - 'arctic.cases.${key}'
      - arctic.settings
      - arctic.out_dir
      - arctic_plan
      - vessel.speed_knots
      - vessel.name
      - vessel.portside_xtd_nm
      - vessel.starboard_xtd_nm
      outs:
      - 'data/processed/arctic/plans/${key}'
      - 'reports/arctic/${key}'
      metrics:
      - 'metrics/arctic/plans/${key}.json': {cache: false}
      - 'metrics/resources/arctic_plan@${key}.json': {cache: false}
  arctic_summary:
    cmd: python -m pipeline stage arctic_summary
    deps:
    - metrics/arctic/plans
    - pipeline/core
    - pipeline/planning
    - pipeline/experiments
    - pipeline/reporting
    - pipeline/arctic/__init__.py
    - pipeline/arctic/params.py
    - pipeline/__init__.py
    - pipeline/__main__.py
    - pipeline/cli.py
    - pipeline/stages/__init__.py
    - pipeline/stages/errors.py
    - pipeline/stages/params.py
    - pipeline/stages/resources.py
    - pipeline/stages/arctic_paths.py
    - pipeline/stages/arctic_summary.py
    params:
    - arctic.cases
    - arctic.settings
    - arctic_plan
    - arctic_summary
    outs:
    - reports/arctic/summary
    metrics:
    - metrics/arctic/summary.json: {cache: false}
    - metrics/resources/arctic_summary.json: {cache: false}
  arctic_sweep:
    cmd: python -m pipeline stage arctic_sweep
    deps:
    - 'data/processed/arctic/cases/${arctic_sweep.case}/scenarios'
    - 'data/processed/arctic/cases/${arctic_sweep.case}/truth.nc'
    - data/processed/arctic/importance.nc
    - data/processed/arctic/test_points.json
    - data/processed/arctic/land.geojson
    - pipeline/core
    - pipeline/planning
    - pipeline/experiments
    - pipeline/reporting
    - pipeline/arctic/__init__.py
    - pipeline/arctic/params.py
    - pipeline/__init__.py
    - pipeline/__main__.py
    - pipeline/cli.py
    - pipeline/stages/__init__.py
    - pipeline/stages/errors.py
    - pipeline/stages/params.py
    - pipeline/stages/resources.py
    - pipeline/stages/arctic_paths.py
    - pipeline/stages/arctic_plan.py
    - pipeline/stages/arctic_sweep.py
    params:
    - seed
    - graph
    - allocation
    - refinement
    - coupled
    - polish
    - sgptools
    - direct_ipopt
    - cmaes
    - direct_ipopt_warm
    - cmaes_warm
    - arctic.settings
    - arctic.out_dir
    - arctic_sweep
    - arctic_plan.n_cruises
    - arctic_plan.noise_seed
    outs:
    - data/processed/arctic/sweep
    - reports/arctic_sweep
    metrics:
    - metrics/arctic_sweep.json: {cache: false}
    - metrics/resources/arctic_sweep.json: {cache: false}
  arctic_ice:
    cmd: python -m pipeline stage arctic_ice
    deps:
    - data/processed/arctic/frame.json
    - data/processed/arctic/obstacles.json
    - data/processed/arctic/roadmap.json
    - 'data/processed/arctic/cases/${arctic_ice.case}/truth.nc'
    - 'data/processed/arctic/cases/${arctic_ice.case}/seaice.nc'
    - 'data/processed/arctic/cases/${arctic_ice.case}/scenarios'
    - pipeline/core
    - pipeline/arctic
    - pipeline/stages/arctic.py
    - pipeline/planning/__init__.py
    - pipeline/planning/params.py
    - pipeline/reporting
    - pipeline/__init__.py
    - pipeline/__main__.py
    - pipeline/cli.py
    - pipeline/stages/__init__.py
    - pipeline/stages/errors.py
    - pipeline/stages/params.py
    - pipeline/stages/resources.py
    - pipeline/stages/arctic_paths.py
    - pipeline/stages/arctic_ice.py
    params:
    - vessel
    - arctic.obstacles.simplify_tol
    - arctic.obstacles.buffer_factors
    - arctic.roadmap
    - arctic.scenario
    - arctic.settings
    - arctic.seed
    - arctic.out_dir
    - arctic.metrics_dir
    - arctic_ice
    outs:
    - data/processed/arctic/ice
    - reports/arctic_ice/ice_map.pdf
    - reports/arctic_ice/ice_map.png
    metrics:
    - metrics/arctic_ice.json: {cache: false}
    - metrics/resources/arctic_ice.json: {cache: false}
  arctic_ice_plan:
    cmd: python -m pipeline stage arctic_ice_plan
    deps:
    - data/processed/arctic/ice
    - 'data/processed/arctic/cases/${arctic_ice.case}/scenarios'
    - 'data/processed/arctic/cases/${arctic_ice.case}/truth.nc'
    - data/processed/arctic/importance.nc
    - pipeline/core
    - pipeline/planning
    - pipeline/experiments
    - pipeline/reporting
    - pipeline/arctic/__init__.py
    - pipeline/arctic/params.py
    - pipeline/__init__.py
    - pipeline/__main__.py
    - pipeline/cli.py
    - pipeline/stages/__init__.py
    - pipeline/stages/errors.py
    - pipeline/stages/params.py
    - pipeline/stages/resources.py
    - pipeline/stages/arctic_paths.py
    - pipeline/stages/arctic_plan.py
    - pipeline/stages/arctic_ice_plan.py
    params:
    - seed
    - graph
    - allocation
    - refinement
    - coupled
    - polish
    - sgptools
    - direct_ipopt
    - cmaes
    - direct_ipopt_warm
    - cmaes_warm
    - arctic.out_dir
    - arctic_ice
    - arctic_plan.n_cruises
    - arctic_plan.noise_seed
    outs:
    - data/processed/arctic/ice_routes
    - reports/arctic_ice/ice_vs_land.csv
    - reports/arctic_ice/ice_vs_land.md
    - reports/arctic_ice/ice_vs_land.tex
    - reports/arctic_ice/ice_vs_land_map.pdf
    - reports/arctic_ice/ice_vs_land_map.png
    metrics:
    - metrics/arctic_ice_plan.json: {cache: false}
    - metrics/resources/arctic_ice_plan.json: {cache: false}
  arctic_replan:
    cmd: python -m pipeline stage arctic_replan
    deps:
    - data/processed/arctic/ice
    - 'data/processed/arctic/cases/${arctic_ice.case}/truth.nc'
    - data/processed/arctic/importance.nc
    - pipeline/core
    - pipeline/planning
    - pipeline/experiments
    - pipeline/reporting
    - pipeline/arctic/__init__.py
    - pipeline/arctic/params.py
    - pipeline/__init__.py
    - pipeline/__main__.py
    - pipeline/cli.py
    - pipeline/stages/__init__.py
    - pipeline/stages/errors.py
    - pipeline/stages/params.py
    - pipeline/stages/resources.py
    - pipeline/stages/arctic_paths.py
    - pipeline/stages/arctic_plan.py
    - pipeline/stages/arctic_replan.py
    params:
    - seed
    - graph
    - allocation
    - refinement
    - coupled
    - polish
    - sgptools
    - direct_ipopt
    - cmaes
    - direct_ipopt_warm
    - cmaes_warm
    - replan
    - vessel.speed_knots
    outs:
    - data/processed/arctic/replan
    - reports/replan
    metrics:
    - metrics/replan.json: {cache: false}
    - metrics/resources/arctic_replan.json: {cache: false}
  report:
    cmd: python -m pipeline stage report
    deps:
    - metrics/arctic
    - reports/arctic
    - reports/arctic_sweep
    - reports/arctic_ice
    - reports/replan
    - reports/synthetic
    - reports/random
    - reports/scaling
    - metrics/arctic_sweep.json
    - metrics/arctic_ice.json
    - metrics/arctic_ice_plan.json
    - metrics/replan.json
    - metrics/benchmark_synthetic.json
    - metrics/benchmark_random.json
    - metrics/benchmark_scaling.json
    - metrics/arctic_large.json
    - metrics/benchmark_random_long.json
    - reports/random_long/summary.md
    - metrics/benchmark_scaling_full.json
    - pipeline/core
    - pipeline/reporting
    - pipeline/planning
    - pipeline/arctic/__init__.py
    - pipeline/arctic/params.py
    - pipeline/planning/__init__.py
    - pipeline/planning/params.py
    - pipeline/__init__.py
    - pipeline/__main__.py
    - pipeline/cli.py
    - pipeline/stages/__init__.py
    - pipeline/stages/errors.py
    - pipeline/stages/params.py
    - pipeline/stages/resources.py
    - pipeline/stages/arctic_paths.py
    - pipeline/stages/report.py
    params:
    - report
    - arctic.cases
    - arctic.settings
    - arctic.frame
    - arctic.metrics_dir
    - arctic_plan.metrics_dir
    - arctic_summary.metrics
    - arctic_sweep.metrics
    - arctic_ice.report_dir
    - arctic_ice.ice_metrics
    - arctic_ice.metrics
    - replan.report_dir
    - replan.metrics
    - benchmark_synthetic.metrics
    - benchmark_synthetic.report_dir
    - benchmark_random.metrics
    - benchmark_random.report_dir
    - benchmark_scaling.metrics
    - benchmark_scaling.report_dir
    - arctic_large.metrics
    outs:
    - reports/report.md: {cache: false}
    - reports/report.html: {cache: false}
    - docs/results.md: {cache: false}
    metrics:
    - metrics/report.json: {cache: false}
    - metrics/resources/report.json: {cache: false}
plots:
- weighted_rmse_vs_budget:
    template: linear
    x: budget_km
    x_label: budget (km)
    y_label: importance-weighted RMSE
    title: 'Arctic sweep: weighted RMSE against budget'
    y:
      reports/arctic_sweep/sweep_plot.csv: [hierarchical_weighted_rmse, graph_weighted_rmse]
- J_vs_budget:
    template: linear
    x: budget_km
    x_label: budget (km)
    y_label: J (posterior trace)
    title: 'Arctic sweep: J against budget'
    y:
      reports/arctic_sweep/sweep_plot.csv: [hierarchical_J, graph_J]
- reports/synthetic/boxplots.png
- reports/arctic_sweep/sweep.png
