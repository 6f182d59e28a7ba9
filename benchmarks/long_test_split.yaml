# The long test split of the random-layout benchmark (issue 18: at least 60 instances), run once
# for the published numbers; too long for the default `dvc repro` (about 15 min on 2 cores):
#   python -m pipeline stage benchmark_random --params benchmarks/long_test_split.yaml
# Keys left out take the defaults of params.yaml. The report stage adds its section when
# metrics/benchmark_random_long.json exists.
benchmark_random:
  split: test
  test_kinds: {cluttered: 4, sparse: 4, open: 4}
  instances_per_layout: 5
  out_dir: data/processed/random_long
  report_dir: reports/random_long
  metrics: metrics/benchmark_random_long.json
