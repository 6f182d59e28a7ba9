# The full sizes of the scaling benchmark (issue 22: up to 200 roadmap vertices, 5,000 obstacles,
# 2,000 test points, 1,000 measurements; 3 seeds per size, benchmark_scaling.n_seeds), run once by hand; about 45-65 minutes on 2 cores (10-20 with one seed; measured times: docs/scaling.md), so not part
# of the default `dvc repro`:
#   python -m pipeline stage benchmark_scaling --params benchmarks/scaling_full.yaml
# Keys left out take the defaults of params.yaml. The report stage adds its section when
# metrics/benchmark_scaling_full.json exists. The graph stage gets the issue's 60 s limit, and a
# node limit (40,000 explored nodes: 22-35 s for 50-150 vertices on the 2-core machine of this
# change) that stops it at the same path on any machine that reaches it within the 60 s.
benchmark_scaling:
  preset: full
  out_dir: data/processed/scaling_full
  report_dir: reports/scaling_full
  metrics: metrics/benchmark_scaling_full.json
  overrides:
    graph: {time_limit_s: 60.0, node_limit: 40000}
    refinement: {n_jobs: 1}
