stages:
  benchmark_synthetic:
    cmd: python -m pipeline stage benchmark_synthetic
    deps: [data/scenarios/synthetic_cluttered.yaml, pipeline/core, pipeline/planning, pipeline/experiments, pipeline/reporting,
      pipeline/__init__.py, pipeline/__main__.py, pipeline/cli.py, pipeline/stages/__init__.py, pipeline/stages/errors.py,
      pipeline/stages/params.py, pipeline/stages/benchmark_synthetic.py]
    params: [seed, graph, allocation, refinement, coupled, polish, direct_ipopt, cmaes, benchmark_synthetic]
    outs: [data/processed/synthetic, reports/synthetic]
    metrics:
    - metrics/benchmark_synthetic.json: {cache: false}
  benchmark_random:
    cmd: python -m pipeline stage benchmark_random
    deps: [pipeline/core, pipeline/planning, pipeline/experiments, pipeline/reporting, pipeline/__init__.py, pipeline/__main__.py,
      pipeline/cli.py, pipeline/stages/__init__.py, pipeline/stages/errors.py, pipeline/stages/params.py, pipeline/stages/benchmark_random.py]
    params: [seed, graph, allocation, refinement, coupled, polish, sgptools, direct_ipopt, cmaes, benchmark_random]
    outs: [data/processed/random, reports/random]
    metrics:
    - metrics/benchmark_random.json: {cache: false}
  arctic_era5:
    cmd: python -m pipeline stage arctic_era5
    deps: [pipeline/core, pipeline/arctic, pipeline/__init__.py, pipeline/__main__.py, pipeline/cli.py, pipeline/stages/__init__.py,
      pipeline/stages/errors.py, pipeline/stages/params.py, pipeline/stages/arctic.py]
    params: [arctic.ingest.source, arctic.era5, arctic.frame, data_dir]
    outs:
    - data/raw/era5: {persist: true}
  arctic_ingest:
    cmd: python -m pipeline stage arctic_ingest
    deps: [../shared/data/seaice, data/raw/era5, pipeline/core, pipeline/arctic, pipeline/__init__.py, pipeline/__main__.py,
      pipeline/cli.py, pipeline/stages/__init__.py, pipeline/stages/errors.py, pipeline/stages/params.py, pipeline/stages/arctic.py]
    params: [arctic.data_dir, arctic.ingest, arctic.era5, data_dir]
    outs: [data/processed/arctic/seaice.nc]
  arctic_frame:
    cmd: python -m pipeline stage arctic_frame
    deps: [pipeline/core, pipeline/arctic, pipeline/__init__.py, pipeline/__main__.py, pipeline/cli.py, pipeline/stages/__init__.py,
      pipeline/stages/errors.py, pipeline/stages/params.py, pipeline/stages/arctic.py]
    params: [arctic.frame, data_dir]
    outs: [data/processed/arctic/frame.json]
  arctic_obstacles:
    cmd: python -m pipeline stage arctic_obstacles
    deps: [data/processed/arctic/frame.json, ../shared/data/cartopy, pipeline/core, pipeline/arctic, pipeline/__init__.py,
      pipeline/__main__.py, pipeline/cli.py, pipeline/stages/__init__.py, pipeline/stages/errors.py, pipeline/stages/params.py,
      pipeline/stages/arctic.py]
    params: [arctic.obstacles, data_dir]
    outs: [data/processed/arctic/obstacles.json, data/processed/arctic/obstacles.geojson]
    metrics:
    - metrics/obstacles.json: {cache: false}
  arctic_roadmap:
    cmd: python -m pipeline stage arctic_roadmap
    deps: [data/processed/arctic/frame.json, data/processed/arctic/obstacles.json, ../shared/data/cartopy, pipeline/core,
      pipeline/arctic, pipeline/__init__.py, pipeline/__main__.py, pipeline/cli.py, pipeline/stages/__init__.py, pipeline/stages/errors.py,
      pipeline/stages/params.py, pipeline/stages/arctic.py]
    params: [arctic.roadmap, arctic.seed, data_dir]
    outs: [data/processed/arctic/roadmap.json]
    metrics:
    - metrics/roadmap.json: {cache: false}
  arctic_truth:
    cmd: python -m pipeline stage arctic_truth
    deps: [data/processed/arctic/seaice.nc, data/processed/arctic/frame.json, data/processed/arctic/obstacles.json, data/processed/arctic/roadmap.json,
      pipeline/core, pipeline/arctic, pipeline/__init__.py, pipeline/__main__.py, pipeline/cli.py, pipeline/stages/__init__.py,
      pipeline/stages/errors.py, pipeline/stages/params.py, pipeline/stages/arctic.py]
    outs: [data/processed/arctic/truth.nc]
    params: [data_dir]
  arctic_gp:
    cmd: python -m pipeline stage arctic_gp
    deps: [data/processed/arctic/seaice.nc, data/processed/arctic/frame.json, data/processed/arctic/obstacles.json, pipeline/core,
      pipeline/arctic, pipeline/__init__.py, pipeline/__main__.py, pipeline/cli.py, pipeline/stages/__init__.py, pipeline/stages/errors.py,
      pipeline/stages/params.py, pipeline/stages/arctic.py]
    params: [arctic.gp, arctic.seed, data_dir]
    metrics:
    - metrics/gp.json: {cache: false}
  arctic_importance:
    cmd: python -m pipeline stage arctic_importance
    deps: [data/processed/arctic/frame.json, data/processed/arctic/obstacles.json, data/processed/arctic/roadmap.json, pipeline/core,
      pipeline/arctic, pipeline/__init__.py, pipeline/__main__.py, pipeline/cli.py, pipeline/stages/__init__.py, pipeline/stages/errors.py,
      pipeline/stages/params.py, pipeline/stages/arctic.py]
    params: [arctic.importance, arctic.seed, data_dir]
    outs: [data/processed/arctic/importance.nc, data/processed/arctic/test_points.json]
  arctic_scenario:
    cmd: python -m pipeline stage arctic_scenario
    deps: [data/processed/arctic/frame.json, data/processed/arctic/obstacles.json, data/processed/arctic/roadmap.json, data/processed/arctic/test_points.json,
      metrics/gp.json, pipeline/core, pipeline/arctic, pipeline/__init__.py, pipeline/__main__.py, pipeline/cli.py, pipeline/stages/__init__.py,
      pipeline/stages/errors.py, pipeline/stages/params.py, pipeline/stages/arctic.py]
    params: [arctic.scenario, data_dir]
    outs: [data/processed/arctic/scenario.yaml]
  arctic_plan:
    cmd: python -m pipeline stage arctic_plan
    deps: [data/processed/arctic/scenario.yaml, data/processed/arctic/truth.nc, pipeline/core, pipeline/planning, pipeline/experiments,
      pipeline/reporting, pipeline/__init__.py, pipeline/__main__.py, pipeline/cli.py, pipeline/stages/__init__.py, pipeline/stages/errors.py,
      pipeline/stages/params.py, pipeline/stages/arctic_plan.py]
    params: [seed, graph, allocation, refinement, direct_ipopt, cmaes, arctic_plan]
    outs: [data/processed/arctic/routes, reports/arctic]
    metrics:
    - metrics/arctic_plan.json: {cache: false}
