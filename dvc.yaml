stages:
  benchmark_synthetic:
    cmd: python -m pipeline stage benchmark_synthetic
    deps:
    - data/scenarios/synthetic_cluttered.yaml
    - pipeline/core
    - pipeline/planning
    - pipeline/experiments
    - pipeline/reporting
    - pipeline/__init__.py
    - pipeline/__main__.py
    - pipeline/cli.py
    - pipeline/stages/__init__.py
    - pipeline/stages/errors.py
    - pipeline/stages/params.py
    - pipeline/stages/resources.py
    - pipeline/stages/benchmark_synthetic.py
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
    - metrics/resources/benchmark_synthetic.json:
        cache: false
  arctic_era5:
    cmd: python -m pipeline stage arctic_era5
    deps:
    - pipeline/core
    - pipeline/arctic
    - pipeline/__init__.py
    - pipeline/__main__.py
    - pipeline/cli.py
    - pipeline/stages/__init__.py
    - pipeline/stages/errors.py
    - pipeline/stages/params.py
    - pipeline/stages/resources.py
    - pipeline/stages/arctic.py
    params:
    - arctic.ingest.source
    - arctic.era5
    - arctic.frame
    - data_dir
    outs:
    - data/raw/era5:
        persist: true
    metrics:
    - metrics/resources/arctic_era5.json:
        cache: false
  arctic_ingest:
    cmd: python -m pipeline stage arctic_ingest
    deps:
    - ../shared/data/seaice
    - data/raw/era5
    - pipeline/core
    - pipeline/arctic
    - pipeline/__init__.py
    - pipeline/__main__.py
    - pipeline/cli.py
    - pipeline/stages/__init__.py
    - pipeline/stages/errors.py
    - pipeline/stages/params.py
    - pipeline/stages/resources.py
    - pipeline/stages/arctic.py
    params:
    - arctic.data_dir
    - arctic.ingest
    - arctic.era5
    - data_dir
    outs:
    - data/processed/arctic/seaice.nc
    metrics:
    - metrics/resources/arctic_ingest.json:
        cache: false
  arctic_frame:
    cmd: python -m pipeline stage arctic_frame
    deps:
    - pipeline/core
    - pipeline/arctic
    - pipeline/__init__.py
    - pipeline/__main__.py
    - pipeline/cli.py
    - pipeline/stages/__init__.py
    - pipeline/stages/errors.py
    - pipeline/stages/params.py
    - pipeline/stages/resources.py
    - pipeline/stages/arctic.py
    params:
    - arctic.frame
    - data_dir
    outs:
    - data/processed/arctic/frame.json
    metrics:
    - metrics/resources/arctic_frame.json:
        cache: false
  arctic_obstacles:
    cmd: python -m pipeline stage arctic_obstacles
    deps:
    - data/processed/arctic/frame.json
    - ../shared/data/cartopy
    - pipeline/core
    - pipeline/arctic
    - pipeline/__init__.py
    - pipeline/__main__.py
    - pipeline/cli.py
    - pipeline/stages/__init__.py
    - pipeline/stages/errors.py
    - pipeline/stages/params.py
    - pipeline/stages/resources.py
    - pipeline/stages/arctic.py
    params:
    - arctic.obstacles
    - data_dir
    outs:
    - data/processed/arctic/obstacles.json
    - data/processed/arctic/obstacles.geojson
    - data/processed/arctic/land.geojson
    metrics:
    - metrics/obstacles.json:
        cache: false
    - metrics/resources/arctic_obstacles.json:
        cache: false
  arctic_roadmap:
    cmd: python -m pipeline stage arctic_roadmap
    deps:
    - data/processed/arctic/frame.json
    - data/processed/arctic/obstacles.json
    - ../shared/data/cartopy
    - pipeline/core
    - pipeline/arctic
    - pipeline/__init__.py
    - pipeline/__main__.py
    - pipeline/cli.py
    - pipeline/stages/__init__.py
    - pipeline/stages/errors.py
    - pipeline/stages/params.py
    - pipeline/stages/resources.py
    - pipeline/stages/arctic.py
    params:
    - arctic.roadmap
    - arctic.seed
    - data_dir
    outs:
    - data/processed/arctic/roadmap.json
    metrics:
    - metrics/roadmap.json:
        cache: false
    - metrics/resources/arctic_roadmap.json:
        cache: false
  arctic_truth:
    cmd: python -m pipeline stage arctic_truth
    deps:
    - data/processed/arctic/seaice.nc
    - data/processed/arctic/frame.json
    - data/processed/arctic/obstacles.json
    - data/processed/arctic/roadmap.json
    - pipeline/core
    - pipeline/arctic
    - pipeline/__init__.py
    - pipeline/__main__.py
    - pipeline/cli.py
    - pipeline/stages/__init__.py
    - pipeline/stages/errors.py
    - pipeline/stages/params.py
    - pipeline/stages/resources.py
    - pipeline/stages/arctic.py
    outs:
    - data/processed/arctic/truth.nc
    params:
    - data_dir
    metrics:
    - metrics/resources/arctic_truth.json:
        cache: false
  arctic_gp:
    cmd: python -m pipeline stage arctic_gp
    deps:
    - data/processed/arctic/seaice.nc
    - data/processed/arctic/frame.json
    - data/processed/arctic/obstacles.json
    - pipeline/core
    - pipeline/arctic
    - pipeline/__init__.py
    - pipeline/__main__.py
    - pipeline/cli.py
    - pipeline/stages/__init__.py
    - pipeline/stages/errors.py
    - pipeline/stages/params.py
    - pipeline/stages/resources.py
    - pipeline/stages/arctic.py
    params:
    - arctic.gp
    - arctic.seed
    - data_dir
    metrics:
    - metrics/gp.json:
        cache: false
    - metrics/resources/arctic_gp.json:
        cache: false
  arctic_importance:
    cmd: python -m pipeline stage arctic_importance
    deps:
    - data/processed/arctic/frame.json
    - data/processed/arctic/obstacles.json
    - data/processed/arctic/roadmap.json
    - pipeline/core
    - pipeline/arctic
    - pipeline/__init__.py
    - pipeline/__main__.py
    - pipeline/cli.py
    - pipeline/stages/__init__.py
    - pipeline/stages/errors.py
    - pipeline/stages/params.py
    - pipeline/stages/resources.py
    - pipeline/stages/arctic.py
    params:
    - arctic.importance
    - arctic.seed
    - data_dir
    outs:
    - data/processed/arctic/importance.nc
    - data/processed/arctic/test_points.json
    metrics:
    - metrics/resources/arctic_importance.json:
        cache: false
  arctic_scenario:
    cmd: python -m pipeline stage arctic_scenario
    deps:
    - data/processed/arctic/frame.json
    - data/processed/arctic/obstacles.json
    - data/processed/arctic/roadmap.json
    - data/processed/arctic/test_points.json
    - metrics/gp.json
    - pipeline/core
    - pipeline/arctic
    - pipeline/__init__.py
    - pipeline/__main__.py
    - pipeline/cli.py
    - pipeline/stages/__init__.py
    - pipeline/stages/errors.py
    - pipeline/stages/params.py
    - pipeline/stages/resources.py
    - pipeline/stages/arctic.py
    params:
    - arctic.scenario
    - data_dir
    outs:
    - data/processed/arctic/scenario.yaml
    metrics:
    - metrics/resources/arctic_scenario.json:
        cache: false
  arctic_plan:
    cmd: python -m pipeline stage arctic_plan
    deps:
    - data/processed/arctic/scenario.yaml
    - data/processed/arctic/truth.nc
    - data/processed/arctic/importance.nc
    - data/processed/arctic/land.geojson
    - ../shared/data/cartopy
    - pipeline/core
    - pipeline/planning
    - pipeline/experiments
    - pipeline/reporting
    - pipeline/__init__.py
    - pipeline/__main__.py
    - pipeline/cli.py
    - pipeline/stages/__init__.py
    - pipeline/stages/errors.py
    - pipeline/stages/params.py
    - pipeline/stages/resources.py
    - pipeline/stages/arctic_plan.py
    params:
    - seed
    - data_dir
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
    - metrics/resources/arctic_plan.json:
        cache: false
  arctic_sweep:
    cmd: python -m pipeline stage arctic_sweep
    deps:
    - data/processed/arctic/scenario.yaml
    - data/processed/arctic/truth.nc
    - data/processed/arctic/importance.nc
    - data/processed/arctic/land.geojson
    - pipeline/core
    - pipeline/planning
    - pipeline/experiments
    - pipeline/reporting
    - pipeline/__init__.py
    - pipeline/__main__.py
    - pipeline/cli.py
    - pipeline/stages/__init__.py
    - pipeline/stages/errors.py
    - pipeline/stages/params.py
    - pipeline/stages/resources.py
    - pipeline/stages/arctic_plan.py
    - pipeline/stages/arctic_sweep.py
    params:
    - seed
    - graph
    - allocation
    - refinement
    - arctic_plan.noise_seed
    - arctic_sweep
    outs:
    - data/processed/arctic/sweep
    - reports/arctic_sweep
    metrics:
    - metrics/arctic_sweep.json:
        cache: false
    - metrics/resources/arctic_sweep.json:
        cache: false
  report:
    cmd: python -m pipeline stage report
    deps:
    - data/processed/arctic/scenario.yaml
    - metrics/arctic_plan.json
    - metrics/arctic_sweep.json
    - metrics/gp.json
    - metrics/obstacles.json
    - metrics/roadmap.json
    - metrics/benchmark_synthetic.json
    - reports/arctic
    - reports/arctic_sweep
    - reports/synthetic
    - metrics/resources/benchmark_synthetic.json
    - metrics/resources/arctic_era5.json
    - metrics/resources/arctic_ingest.json
    - metrics/resources/arctic_frame.json
    - metrics/resources/arctic_obstacles.json
    - metrics/resources/arctic_roadmap.json
    - metrics/resources/arctic_truth.json
    - metrics/resources/arctic_gp.json
    - metrics/resources/arctic_importance.json
    - metrics/resources/arctic_scenario.json
    - metrics/resources/arctic_plan.json
    - metrics/resources/arctic_sweep.json
    - pipeline/core
    - pipeline/reporting
    - pipeline/__init__.py
    - pipeline/__main__.py
    - pipeline/cli.py
    - pipeline/stages/__init__.py
    - pipeline/stages/errors.py
    - pipeline/stages/params.py
    - pipeline/stages/resources.py
    - pipeline/stages/report.py
    params:
    - report
    outs:
    - reports/report.md:
        cache: false
    - reports/report.html:
        cache: false
    metrics:
    - metrics/report.json:
        cache: false
    - metrics/resources/report.json:
        cache: false
plots:
- weighted_rmse_vs_budget:
    template: linear
    x: budget_km
    x_label: budget (km)
    y_label: importance-weighted RMSE
    title: 'Arctic sweep: weighted RMSE against budget'
    y:
      reports/arctic_sweep/sweep_plot.csv:
      - hierarchical_weighted_rmse
      - graph_weighted_rmse
- J_vs_budget:
    template: linear
    x: budget_km
    x_label: budget (km)
    y_label: J (posterior trace)
    title: 'Arctic sweep: J against budget'
    y:
      reports/arctic_sweep/sweep_plot.csv:
      - hierarchical_J
      - graph_J
- reports/synthetic/boxplots.png
- reports/arctic_sweep/sweep.png
