"""The random-layout benchmark with the optional sgptools peer, for an environment that
has the ``[peers]`` extra (TensorFlow, GPflow) installed.

Runs our graph-based methods and ``sgptools`` on the same instances (``benchmark_random.split``) as the
``benchmark_random`` stage (CMA-ES and direct IPOPT are left out to keep it short;
their numbers are in ``reports/random``) and writes ``reports/random_peers/*`` and
``metrics/benchmark_random_peers.json``; routes go to ``--routes`` (not tracked).

    PYTHONPATH=. python benchmarks/peer_random.py [--routes /tmp/random_peers]
"""
from __future__ import annotations

import argparse
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

from pipeline.stages.benchmark_random import run_benchmark_random  # noqa: E402
from pipeline.stages.params import load_params, params_from_dict  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--routes", default="/tmp/random_peers")
    a = ap.parse_args()
    base = load_params()
    d = base.model_dump(mode="json")
    d["benchmark_random"].update(methods=["hierarchical", "hierarchical_coupled", "hierarchical_polish", "graph"],
                                 optional_methods=["sgptools"], out_dir=a.routes,
                                 report_dir="reports/random_peers", metrics="metrics/benchmark_random_peers.json")
    run_benchmark_random(params_from_dict(d, "peer_random"))


if __name__ == "__main__":
    main()
