stages:
  benchmark_synthetic:
    cmd: python -m pipeline stage benchmark_synthetic
    deps:
      - data/scenarios/synthetic_cluttered.yaml
      - pipeline/benchmark.py
      - pipeline/planners.py
      - pipeline/graph.py
      - pipeline/allocation.py
      - pipeline/refinement.py
      - pipeline/splines.py
      - pipeline/baselines.py
      - pipeline/evaluation.py
      - pipeline/gp.py
      - pipeline/scenario.py
      - pipeline/figures.py
      - pipeline/report.py
      - pipeline/stages.py
    params:
      - seed
      - graph
      - allocation
      - refinement
      - direct_ipopt
      - cmaes
      - benchmark_synthetic
    outs:
      - data/processed/synthetic
      - reports/synthetic
    metrics:
      - metrics/benchmark_synthetic.json:
          cache: false
  arctic_era5:
    cmd: python -m pipeline stage arctic_era5
    deps: [pipeline/era5.py]
    params: [arctic.ingest.source, arctic.era5, arctic.frame]
    outs:
      - data/raw/era5:
          persist: true
  arctic_ingest:
    cmd: python -m pipeline stage arctic_ingest
    deps: [pipeline/ingest.py, ../shared/data/seaice, data/raw/era5]
    params: [arctic.data_dir, arctic.ingest, arctic.era5]
    outs: [data/processed/arctic/seaice.nc]
  arctic_frame:
    cmd: python -m pipeline stage arctic_frame
    deps: [pipeline/arctic.py]
    params: [arctic.frame]
    outs: [data/processed/arctic/frame.json]
  arctic_obstacles:
    cmd: python -m pipeline stage arctic_obstacles
    deps: [pipeline/obstacles.py, data/processed/arctic/frame.json, ../shared/data/cartopy]
    params: [arctic.obstacles]
    outs: [data/processed/arctic/obstacles.json, data/processed/arctic/obstacles.geojson]
    metrics: [{metrics/obstacles.json: {cache: false}}]
  arctic_roadmap:
    cmd: python -m pipeline stage arctic_roadmap
    deps: [pipeline/roadmap.py, data/processed/arctic/frame.json, data/processed/arctic/obstacles.json, ../shared/data/cartopy]
    params: [arctic.roadmap, arctic.seed]
    outs: [data/processed/arctic/roadmap.json]
    metrics: [{metrics/roadmap.json: {cache: false}}]
  arctic_truth:
    cmd: python -m pipeline stage arctic_truth
    deps: [pipeline/arctic.py, data/processed/arctic/seaice.nc, data/processed/arctic/frame.json, data/processed/arctic/obstacles.json, data/processed/arctic/roadmap.json]
    outs: [data/processed/arctic/truth.nc]
  arctic_gp:
    cmd: python -m pipeline stage arctic_gp
    deps: [pipeline/gp.py, data/processed/arctic/seaice.nc, data/processed/arctic/frame.json, data/processed/arctic/obstacles.json]
    params: [arctic.gp, arctic.seed]
    metrics: [{metrics/gp.json: {cache: false}}]
  arctic_importance:
    cmd: python -m pipeline stage arctic_importance
    deps: [pipeline/arctic.py, data/processed/arctic/frame.json, data/processed/arctic/obstacles.json, data/processed/arctic/roadmap.json]
    params: [arctic.importance, arctic.seed]
    outs: [data/processed/arctic/importance.nc, data/processed/arctic/test_points.json]
  arctic_scenario:
    cmd: python -m pipeline stage arctic_scenario
    deps: [pipeline/scenario.py, data/processed/arctic/frame.json, data/processed/arctic/obstacles.json, data/processed/arctic/roadmap.json, data/processed/arctic/test_points.json, metrics/gp.json]
    params: [arctic.scenario]
    outs: [data/processed/arctic/scenario.yaml]
  arctic_plan:
    cmd: python -m pipeline stage arctic_plan
    deps:
      - data/processed/arctic/scenario.yaml
      - data/processed/arctic/truth.nc
      - pipeline/planners.py
      - pipeline/benchmark.py
      - pipeline/graph.py
      - pipeline/allocation.py
      - pipeline/refinement.py
      - pipeline/splines.py
      - pipeline/baselines.py
      - pipeline/evaluation.py
      - pipeline/figures.py
      - pipeline/stages.py
    params:
      - seed
      - graph
      - allocation
      - refinement
      - direct_ipopt
      - cmaes
      - arctic_plan
    outs:
      - data/processed/arctic/routes
      - reports/arctic
    metrics:
      - metrics/arctic_plan.json:
          cache: false
