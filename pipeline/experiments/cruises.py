"""Repeated simulated cruises of planned routes and the paired comparisons the Arctic tables show (pure).

Every route of a case is sailed ``n_cruises`` times, once per noise seed
(:func:`pipeline.core.reconstruction.repeated_cruises`; the same seeds for
every route, so two routes see the same noise draws). A comparison of two
routes (a method against graph-only at the same budget, or the high budget
against the low one for the same method) is the paired difference of their
weighted RMSE over those seeds: the mean difference, its 95% interval (a
seeded percentile bootstrap over seeds), the relative difference (mean
difference over the reference's mean, with the bootstrap interval of that
ratio), the Wilcoxon signed-rank p-value and the number of cruises. The
intervals cover the measurement noise only: the truth field of a case is one
day (or month) of real ice, not a sample.

Keys are ``(setting, budget_label, method)``.
"""
from __future__ import annotations

import math

import numpy as np

from ..core.reconstruction import CruiseErrors, MapSetup, repeated_cruises

__all__ = ["cruise_seeds", "evaluate_routes", "paired_difference", "comparisons", "HIERARCHICAL_PREFIX"]

#: Methods whose name starts with this are variants of the hierarchical method.
HIERARCHICAL_PREFIX = "hierarchical"


def cruise_seeds(noise_seed: int, n_cruises: int) -> list[int]:
    """The noise seeds of the repeated cruises: ``noise_seed .. noise_seed + n_cruises - 1``."""
    return list(range(int(noise_seed), int(noise_seed) + int(n_cruises)))


def evaluate_routes(routes: dict, kernels: dict, test_points: dict, setup: MapSetup, seeds) -> dict:
    """:class:`~pipeline.core.reconstruction.CruiseErrors` per key for every route mapping in ``routes``.

    ``kernels`` and ``test_points`` map each key to the kernel and the test
    points (m, 2) of the scenario the route was planned on.
    """
    return {k: repeated_cruises(setup, kernels[k], np.asarray(r["measurements"], float), test_points[k], seeds)
            for k, r in routes.items()}


def paired_difference(a: np.ndarray, b: np.ndarray, *, seed: int, n_boot: int) -> dict:
    """``a - b`` paired over cruises: mean, 95% bootstrap interval, relative change, Wilcoxon p, n.

    ``a``, ``b`` (c,) are the same cruises' errors of two routes. The relative
    change is ``mean(a - b) / mean(b)`` (a fraction; negative: ``a`` is lower).
    """
    from scipy.stats import wilcoxon

    a, b = np.asarray(a, float), np.asarray(b, float)
    d = a - b
    n = len(d)
    rng = np.random.default_rng(int(seed))
    idx = rng.integers(0, n, size=(int(n_boot), n))
    boot_d = d[idx].mean(axis=1)
    boot_rel = boot_d / b[idx].mean(axis=1)
    if n > 1 and np.any(d != 0):
        p = float(wilcoxon(a, b).pvalue)
    else:
        p = 1.0
    return {"mean_difference": float(d.mean()),
            "ci_low": float(np.percentile(boot_d, 2.5)), "ci_high": float(np.percentile(boot_d, 97.5)),
            "relative": float(d.mean() / b.mean()) if b.mean() != 0 else math.nan,
            "relative_ci_low": float(np.percentile(boot_rel, 2.5)),
            "relative_ci_high": float(np.percentile(boot_rel, 97.5)),
            "wilcoxon_p": p, "n_cruises": int(n),
            "excludes_zero": bool(np.percentile(boot_d, 97.5) < 0 or np.percentile(boot_d, 2.5) > 0)}


def comparisons(errors: dict[tuple, CruiseErrors], *, reference: str, low: str, high: str, seed: int,
                n_boot: int) -> dict:
    """The paired comparisons of a case.

    ``vs_reference[(setting, budget, method)]``: the method against
    ``reference`` (graph-only) at the same setting and budget;
    ``high_vs_low[(setting, method)]``: budget ``high`` against ``low``;
    ``vs_prior[(setting, budget, method)]``: the mean weighted RMSE against the
    prior-only map, ``1 - wRMSE / prior`` (no interval: the prior map has no noise).
    """
    out = {"vs_reference": {}, "high_vs_low": {}, "vs_prior": {}}
    for (st, b, m), e in errors.items():
        ref = errors.get((st, b, reference))
        if ref is not None and m != reference:
            out["vs_reference"][(st, b, m)] = paired_difference(e.weighted_rmse, ref.weighted_rmse,
                                                                seed=seed, n_boot=n_boot)
        out["vs_prior"][(st, b, m)] = {"reduction": float(1.0 - e.weighted_rmse.mean() / e.prior_weighted_rmse),
                                       "prior_weighted_rmse": e.prior_weighted_rmse}
        if b == high and (st, low, m) in errors and high != low:
            out["high_vs_low"][(st, m)] = paired_difference(e.weighted_rmse, errors[(st, low, m)].weighted_rmse,
                                                            seed=seed, n_boot=n_boot)
    return out
