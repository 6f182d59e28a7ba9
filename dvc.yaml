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
