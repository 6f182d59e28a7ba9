# Parameters of every stage. Keys left out fall back to the defaults in
# pipeline/config.py (planners) and each stage's module.
seed: 0
data_dir: null            # null: $PIPELINE_DATA_DIR, else ../shared/data

graph:                    # stage (i): globally optimal graph path
  method: bnb             # bnb (exact branch-and-bound) | miqp (cvxpy + SCIP)
  time_limit_s: 60.0
  snap_tol: 1.0e-6

benchmark_synthetic:
  map: data/scenarios/synthetic_cluttered.yaml
  n_instances: 20
  seed: 0
  n_test_points: 35
  n_measurements: 60
  min_separation: 1.0
  methods: [hierarchical, graph, direct_ipopt, cmaes]
  n_jobs: 2
