stages:
  benchmark_synthetic:
    cmd: python -m pipeline stage benchmark_synthetic
    deps: [data/scenarios/synthetic_cluttered.yaml, pipeline/core, pipeline/planning, pipeline/experiments, pipeline/reporting,
      pipeline/__init__.py, pipeline/__main__.py, pipeline/cli.py, pipeline/stages/__init__.py, pipeline/stages/errors.py,
      pipeline/stages/params.py, pipeline/stages/benchmark_synthetic.py, pipeline/arctic/__init__.py, pipeline/arctic/params.py]
    params: [seed, graph, allocation, refinement, direct_ipopt, cmaes, benchmark_synthetic]
    outs: [data/processed/synthetic, reports/synthetic]
    metrics:
    - metrics/benchmark_synthetic.json: {cache: false}
  arctic_era5:
    cmd: python -m pipeline stage arctic_era5
    deps: [pipeline/core, pipeline/arctic, pipeline/__init__.py, pipeline/__main__.py, pipeline/cli.py, pipeline/stages/__init__.py,
      pipeline/stages/errors.py, pipeline/stages/params.py, pipeline/stages/arctic.py, pipeline/planning/__init__.py, pipeline/planning/params.py]
    params: [arctic.ingest.source, arctic.era5, arctic.frame]
    outs:
    - data/raw/era5: {persist: true}
  arctic_ingest:
    cmd: python -m pipeline stage arctic_ingest
    deps: [../shared/data/seaice, data/raw/era5, pipeline/core, pipeline/arctic, pipeline/__init__.py, pipeline/__main__.py,
      pipeline/cli.py, pipeline/stages/__init__.py, pipeline/stages/errors.py, pipeline/stages/params.py, pipeline/stages/arctic.py,
      pipeline/planning/__init__.py, pipeline/planning/params.py]
    params: [data_dir, arctic.data_dir, arctic.ingest, arctic.era5, arctic.out_dir]
    outs: [data/processed/arctic/seaice.nc]
  arctic_frame:
    cmd: python -m pipeline stage arctic_frame
    deps: [pipeline/core, pipeline/arctic, pipeline/__init__.py, pipeline/__main__.py, pipeline/cli.py, pipeline/stages/__init__.py,
      pipeline/stages/errors.py, pipeline/stages/params.py, pipeline/stages/arctic.py, pipeline/planning/__init__.py, pipeline/planning/params.py]
    params: [arctic.frame, arctic.out_dir]
    outs: [data/processed/arctic/frame.json]
  arctic_obstacles:
    cmd: python -m pipeline stage arctic_obstacles
    deps: [data/processed/arctic/frame.json, ../shared/data/cartopy, pipeline/core, pipeline/arctic, pipeline/__init__.py,
      pipeline/__main__.py, pipeline/cli.py, pipeline/stages/__init__.py, pipeline/stages/errors.py, pipeline/stages/params.py,
      pipeline/stages/arctic.py, pipeline/planning/__init__.py, pipeline/planning/params.py]
    params: [data_dir, arctic.data_dir, arctic.obstacles, arctic.out_dir, arctic.metrics_dir]
    outs: [data/processed/arctic/obstacles.json, data/processed/arctic/obstacles.geojson]
    metrics:
    - metrics/obstacles.json: {cache: false}
  arctic_roadmap:
    cmd: python -m pipeline stage arctic_roadmap
    deps: [data/processed/arctic/frame.json, data/processed/arctic/obstacles.json, ../shared/data/cartopy, pipeline/core,
      pipeline/arctic, pipeline/__init__.py, pipeline/__main__.py, pipeline/cli.py, pipeline/stages/__init__.py, pipeline/stages/errors.py,
      pipeline/stages/params.py, pipeline/stages/arctic.py, pipeline/planning/__init__.py, pipeline/planning/params.py]
    params: [data_dir, arctic.data_dir, arctic.obstacles.cartopy_dir, arctic.obstacles.resolution, arctic.roadmap, arctic.seed,
      arctic.out_dir, arctic.metrics_dir]
    outs: [data/processed/arctic/roadmap.json]
    metrics:
    - metrics/roadmap.json: {cache: false}
  arctic_truth:
    cmd: python -m pipeline stage arctic_truth
    deps: [data/processed/arctic/seaice.nc, data/processed/arctic/frame.json, data/processed/arctic/obstacles.json, data/processed/arctic/roadmap.json,
      pipeline/core, pipeline/arctic, pipeline/__init__.py, pipeline/__main__.py, pipeline/cli.py, pipeline/stages/__init__.py,
      pipeline/stages/errors.py, pipeline/stages/params.py, pipeline/stages/arctic.py, pipeline/planning/__init__.py, pipeline/planning/params.py]
    outs: [data/processed/arctic/truth.nc]
    params: [arctic.out_dir]
  arctic_gp:
    cmd: python -m pipeline stage arctic_gp
    deps: [data/processed/arctic/seaice.nc, data/processed/arctic/frame.json, data/processed/arctic/obstacles.json, pipeline/core,
      pipeline/arctic, pipeline/__init__.py, pipeline/__main__.py, pipeline/cli.py, pipeline/stages/__init__.py, pipeline/stages/errors.py,
      pipeline/stages/params.py, pipeline/stages/arctic.py, pipeline/planning/__init__.py, pipeline/planning/params.py]
    params: [arctic.gp, arctic.seed, arctic.out_dir, arctic.metrics_dir]
    metrics:
    - metrics/gp.json: {cache: false}
  arctic_importance:
    cmd: python -m pipeline stage arctic_importance
    deps: [data/processed/arctic/frame.json, data/processed/arctic/obstacles.json, data/processed/arctic/roadmap.json, pipeline/core,
      pipeline/arctic, pipeline/__init__.py, pipeline/__main__.py, pipeline/cli.py, pipeline/stages/__init__.py, pipeline/stages/errors.py,
      pipeline/stages/params.py, pipeline/stages/arctic.py, pipeline/planning/__init__.py, pipeline/planning/params.py]
    params: [data_dir, arctic.data_dir, arctic.importance, arctic.seed, arctic.out_dir]
    outs: [data/processed/arctic/importance.nc, data/processed/arctic/test_points.json]
  arctic_scenario:
    cmd: python -m pipeline stage arctic_scenario
    deps: [data/processed/arctic/frame.json, data/processed/arctic/obstacles.json, data/processed/arctic/roadmap.json, data/processed/arctic/test_points.json,
      metrics/gp.json, pipeline/core, pipeline/arctic, pipeline/__init__.py, pipeline/__main__.py, pipeline/cli.py, pipeline/stages/__init__.py,
      pipeline/stages/errors.py, pipeline/stages/params.py, pipeline/stages/arctic.py, pipeline/planning/__init__.py, pipeline/planning/params.py]
    params: [arctic.scenario, arctic.frame, arctic.roadmap.start, arctic.roadmap.goal, arctic.out_dir, arctic.metrics_dir]
    outs: [data/processed/arctic/scenario.yaml]
  arctic_plan:
    cmd: python -m pipeline stage arctic_plan
    deps: [data/processed/arctic/scenario.yaml, data/processed/arctic/truth.nc, pipeline/core, pipeline/planning, pipeline/experiments,
      pipeline/reporting, pipeline/__init__.py, pipeline/__main__.py, pipeline/cli.py, pipeline/stages/__init__.py, pipeline/stages/errors.py,
      pipeline/stages/params.py, pipeline/stages/arctic_plan.py, pipeline/arctic/__init__.py, pipeline/arctic/params.py]
    params: [seed, graph, allocation, refinement, direct_ipopt, cmaes, data_dir, arctic.data_dir, arctic_plan]
    outs: [data/processed/arctic/routes, reports/arctic]
    metrics:
    - metrics/arctic_plan.json: {cache: false}
  arctic_ice:
    cmd: python -m pipeline stage arctic_ice
    deps: [data/processed/arctic/frame.json, data/processed/arctic/obstacles.json, data/processed/arctic/roadmap.json,
      data/processed/arctic/truth.nc, data/processed/arctic/seaice.nc, data/processed/arctic/test_points.json,
      metrics/gp.json, pipeline/core, pipeline/arctic, pipeline/reporting, pipeline/__init__.py, pipeline/__main__.py,
      pipeline/cli.py, pipeline/stages/__init__.py, pipeline/stages/errors.py, pipeline/stages/params.py,
      pipeline/stages/arctic.py, pipeline/stages/arctic_ice.py, pipeline/planning/__init__.py, pipeline/planning/params.py]
    params: [vessel, arctic.obstacles.simplify_tol, arctic.obstacles.buffer_factors, arctic.roadmap, arctic.scenario,
      arctic.seed, arctic.out_dir, arctic.metrics_dir, arctic_ice.report_dir]
    outs: [data/processed/arctic/ice_nogo.nc, data/processed/arctic/obstacles_ice.json, data/processed/arctic/roadmap_ice.json,
      data/processed/arctic/scenario_ice.yaml, reports/arctic_ice/ice_map.pdf, reports/arctic_ice/ice_map.png]
    metrics:
    - metrics/arctic_ice.json: {cache: false}
  arctic_ice_plan:
    cmd: python -m pipeline stage arctic_ice_plan
    deps: [data/processed/arctic/scenario.yaml, data/processed/arctic/scenario_ice.yaml, data/processed/arctic/ice_nogo.nc,
      data/processed/arctic/truth.nc, data/processed/arctic/importance.nc, pipeline/core, pipeline/planning, pipeline/reporting, pipeline/__init__.py, pipeline/__main__.py, pipeline/cli.py,
      pipeline/stages/__init__.py, pipeline/stages/errors.py, pipeline/stages/params.py, pipeline/stages/arctic_ice_plan.py,
      pipeline/arctic/__init__.py, pipeline/arctic/params.py]
    params: [seed, graph, allocation, refinement, direct_ipopt, cmaes, arctic_ice]
    outs: [data/processed/arctic/ice_routes, reports/arctic_ice/ice_vs_land.csv, reports/arctic_ice/ice_vs_land.md,
      reports/arctic_ice/ice_vs_land.tex, reports/arctic_ice/ice_vs_land_map.pdf, reports/arctic_ice/ice_vs_land_map.png]
    metrics:
    - metrics/arctic_ice_plan.json: {cache: false}
  arctic_replan:
    cmd: python -m pipeline stage arctic_replan
    deps: [data/processed/arctic/scenario_ice.yaml, data/processed/arctic/ice_nogo.nc, data/processed/arctic/truth.nc,
      data/processed/arctic/importance.nc, pipeline/core, pipeline/planning, pipeline/reporting, pipeline/__init__.py,
      pipeline/__main__.py, pipeline/cli.py, pipeline/stages/__init__.py, pipeline/stages/errors.py, pipeline/stages/params.py,
      pipeline/stages/arctic_replan.py, pipeline/arctic/__init__.py, pipeline/arctic/params.py]
    params: [seed, graph, allocation, refinement, direct_ipopt, cmaes, replan, vessel.speed_knots]
    outs: [data/processed/arctic/replan, reports/replan]
    metrics:
    - metrics/replan.json: {cache: false}
