"""A diagnostic, not a method: what if the planner knew where the prior map is wrong?

The underway setting's objective weights each quadrature node by its importance and the GP's
posterior variance there, which a stationary GP spreads evenly. This script plans one case,
setting and budget once with those weights as they are (``--weights plain``), and once with every
node's weight multiplied by the *truth's* squared error of the prior mean, smoothed over one
kernel length scale (``--weights oracle``: it reads the truth, so no planner may use it). Each
route is sailed ``arctic_plan.n_cruises`` times as ``arctic_plan`` does and compared with
graph-only on the same seeds (:func:`pipeline.experiments.cruises.paired_difference`, as in the
stage). If even the oracle weights leave the route far from a goal, the objective's weights are not
what holds the map back.

    python benchmarks/arctic_oracle_weights.py --case april --setting underway --budget 65 \\
        --methods graph,hierarchical_coupled --weights plain,oracle

Needs the outputs of ``dvc repro arctic_scenario`` (the scenario, truth and importance files).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from pipeline.core.reconstruction import repeated_cruises  # noqa: E402
from pipeline.experiments.cruises import cruise_seeds, paired_difference  # noqa: E402
from pipeline.planning.registry import plan  # noqa: E402
from pipeline.stages.arctic_paths import scenario_path, shared_path  # noqa: E402
from pipeline.stages.arctic_plan import load_budget_scenarios, load_map_setup  # noqa: E402
from pipeline.stages.params import load_params  # noqa: E402


def oracle_weights(scenario, setup) -> np.ndarray:
    """The scenario's node weights (m,) times the truth's squared prior-mean error around each node
    (Gaussian window of one kernel length scale over the water cells), rescaled to the same sum."""
    nodes = np.asarray(scenario.test_points, float)
    w = np.asarray(scenario.test_weights, float)
    sq = (setup.truth_values - setup.prior_mean) ** 2
    d2 = ((nodes[:, None, :] - setup.xy[None, :, :]) ** 2).sum(-1)
    win = np.exp(-d2 / (2.0 * scenario.kernel.lengthscale ** 2))
    amp = (win * sq[None, :]).sum(1) / win.sum(1)
    w2 = w * amp
    return w2 * w.sum() / w2.sum()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--params", default="params.yaml")
    ap.add_argument("--case", default="april")
    ap.add_argument("--setting", default="underway")
    ap.add_argument("--budget", type=float, default=65.0)
    ap.add_argument("--methods", default="graph,hierarchical_coupled")
    ap.add_argument("--weights", default="plain,oracle")
    a = ap.parse_args()
    params = load_params(a.params)
    base, scens, _ = load_budget_scenarios("arctic_oracle_weights", scenario_path(params.arctic, a.case, a.setting),
                                           [a.budget])
    if base.test_weights is None:
        raise SystemExit(f"setting {a.setting!r} has no node weights (the paper's trace); use an underway setting")
    setup, _ = load_map_setup(base)
    tp = np.asarray(json.loads(shared_path(params.arctic, "test_points.json").read_text())["points"], float)
    seeds = cruise_seeds(params.arctic_plan.noise_seed, params.arctic_plan.n_cruises)
    planner = params.planner().with_overrides(params.arctic_plan.overrides)
    errors, reference = {}, None
    for kind in a.weights.split(","):
        if kind not in ("plain", "oracle"):
            raise SystemExit(f"--weights: {kind!r} is neither plain nor oracle")
        sc = scens[0] if kind == "plain" else dataclasses.replace(scens[0], test_weights=oracle_weights(scens[0], setup))
        for m in a.methods.split(","):
            if m == "graph" and reference is not None:
                continue                    # the graph route ignores the weights: plan it once
            t0 = time.perf_counter()
            r = plan(sc, m, planner)
            e = repeated_cruises(setup, sc.kernel, np.asarray(r["measurements"], float), tp, seeds)
            errors[(kind, m)] = e.weighted_rmse
            if m == "graph":
                reference = e.weighted_rmse
            print(f"{kind:6s} {m:22s} J {r['objective']:.4f} ({r['status']}) length {r['length']:.2f} "
                  f"{time.perf_counter() - t0:6.1f} s  wRMSE {e.weighted_rmse.mean():.5f} "
                  f"(GP-expected {e.expected_weighted_rmse:.5f})", flush=True)
    if reference is None:
        return
    for (kind, m), x in errors.items():
        if m == "graph":
            continue
        d = paired_difference(x, reference, seed=params.arctic_plan.noise_seed, n_boot=params.arctic_plan.n_boot)
        print(f"{kind:6s} {m:22s} vs graph-only {100 * d['relative']:+.1f}% "
              f"[{100 * d['relative_ci_low']:+.1f}, {100 * d['relative_ci_high']:+.1f}] "
              f"({d['n_cruises']} paired cruises, Wilcoxon p = {d['wilcoxon_p']:.2g})")


if __name__ == "__main__":
    main()
