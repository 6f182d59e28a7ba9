"""Statistics of paired comparisons: bootstrap intervals and the Wilcoxon signed-rank test.

Every comparison of two methods in the benchmarks (and of two plans over the same
simulated cruises in the Arctic stages) is *paired*: method ``a`` and method ``b``
were run on the same instances (or noise seeds), so each quantity is computed from
the per-pair values and the bootstrap resamples pairs, never the two samples apart.

The API (all functions take 1-D arrays of equal length ``n``, one entry per pair):

* :func:`median_ci` -- median of one sample with its percentile-bootstrap interval;
* :func:`paired_difference` -- mean (or median) of ``a - b`` with its interval and
  the Wilcoxon signed-rank p-value of ``a - b``;
* :func:`paired_ratio` -- median of the per-pair ratios ``a / b`` with its interval
  and the Wilcoxon p-value of ``log(a / b)``;
* :func:`ratio_of_medians` -- ``median(a) / median(b)`` (e.g. a speed-up) with its
  paired-bootstrap interval;
* :func:`win_rate` -- share of pairs where ``a < b`` (lower is better) with its
  interval and the Wilcoxon p-value of ``a - b``.

Each returns a :class:`PairedStat` (``estimate, ci_low, ci_high, p_value, n``).
The interval is the percentile bootstrap at ``level`` (``statistics.level``; 0.95: the 2.5% and 97.5%
order statistics of ``n_boot`` resamples of the pairs, drawn by
``numpy.random.default_rng(seed)``), so every number is reproducible from the seed.

Unverified results. Benchmarks score an unverified route as ``+inf`` (worse than any
verified one). :func:`finite_for_ranks` replaces ``+inf`` by a finite value above
every finite one, so that rank-based statistics (the Wilcoxon test, medians) treat it
as the worst; ratios with an infinite side are ``0`` (a finite, b infinite) or
``inf``; pairs with both sides infinite are ties (ratio 1, difference 0).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

__all__ = ["PairedStat", "median_ci", "paired_difference", "paired_ratio", "win_rate", "ratio_of_medians",
           "finite_for_ranks", "wilcoxon_p"]


@dataclasses.dataclass(frozen=True)
class PairedStat:
    """An estimate with its bootstrap interval, the Wilcoxon p-value and the pair count.

    ``p_value`` is ``nan`` where no test applies (one sample, or no pairs);
    every field is ``nan`` (``n`` 0) when there are no pairs.
    """

    estimate: float
    ci_low: float
    ci_high: float
    p_value: float
    n: int

    def as_dict(self, prefix: str = "") -> dict:
        """``{prefix + field: value}``, JSON-ready (for tables and metrics)."""
        return {f"{prefix}{k}": v for k, v in dataclasses.asdict(self).items()}


_EMPTY = PairedStat(math.nan, math.nan, math.nan, math.nan, 0)


def _pair(a, b) -> tuple[np.ndarray, np.ndarray]:
    a = np.asarray(a, dtype=float).reshape(-1)
    b = np.asarray(b, dtype=float).reshape(-1)
    if a.shape != b.shape:
        raise ValueError(f"paired samples need equal lengths, got {a.size} and {b.size}")
    if np.isnan(a).any() or np.isnan(b).any():
        raise ValueError("paired samples contain NaN (score an unverified result as +inf, not NaN)")
    return a, b


def _interval(values: np.ndarray, statistic, seed: int, n_boot: int, level: float) -> tuple[float, float]:
    """Percentile-bootstrap interval of ``statistic(sample, axis=1)`` over rows of ``values`` (n, k)."""
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must lie in (0, 1), got {level}")
    if n_boot < 1:
        raise ValueError(f"n_boot must be >= 1, got {n_boot}")
    n = len(values)
    idx = np.random.default_rng(seed).integers(n, size=(int(n_boot), n))
    with np.errstate(invalid="ignore"):
        boots = statistic(values[idx])
    # order statistics, no interpolation: an infinite resample statistic stays infinite
    lo = np.quantile(boots, (1 - level) / 2, method="lower")
    hi = np.quantile(boots, 1 - (1 - level) / 2, method="higher")
    return float(lo), float(hi)


def finite_for_ranks(*samples: np.ndarray) -> list[np.ndarray]:
    """Copies of ``samples`` with ``+inf`` replaced by one finite value above every finite entry
    of all of them (``2 max|x| + 1``), so rank-based statistics count it as the worst."""
    arrs = [np.asarray(s, dtype=float).copy() for s in samples]
    fin = np.concatenate([s[np.isfinite(s)] for s in arrs] + [np.zeros(1)])
    big = 2.0 * float(np.max(np.abs(fin))) + 1.0
    for s in arrs:
        s[np.isposinf(s)] = big
    return arrs


def wilcoxon_p(d: np.ndarray) -> float:
    """Two-sided Wilcoxon signed-rank p-value of paired differences ``d`` (``scipy.stats.wilcoxon``,
    zero differences dropped); 1.0 when every difference is zero, ``nan`` for fewer than 1 pair."""
    from scipy.stats import wilcoxon

    d = np.asarray(d, dtype=float)
    if d.size == 0:
        return math.nan
    if not np.any(d != 0):
        return 1.0
    return float(wilcoxon(d, zero_method="wilcox", alternative="two-sided").pvalue)


def median_ci(x, *, seed: int, n_boot: int, level: float) -> PairedStat:
    """Median of ``x`` (n,) with its bootstrap interval (``p_value`` nan). ``+inf`` entries count
    as the largest values (the median may then be ``inf``)."""
    x = np.asarray(x, dtype=float).reshape(-1)
    if x.size == 0:
        return _EMPTY
    lo, hi = _interval(x[:, None], lambda v: np.median(v[..., 0], axis=1), seed, n_boot, level)
    return PairedStat(float(np.median(x)), lo, hi, math.nan, int(x.size))


def paired_difference(a, b, *, seed: int, n_boot: int, level: float,
                      statistic: str = "mean") -> PairedStat:
    """``statistic`` (``"mean"`` or ``"median"``) of the per-pair differences ``a - b`` with its
    bootstrap interval and the Wilcoxon signed-rank p-value; ``a``, ``b`` (n,) finite."""
    a, b = _pair(a, b)
    if not (np.isfinite(a).all() and np.isfinite(b).all()):
        raise ValueError("paired_difference needs finite values (use paired_ratio or win_rate "
                         "for samples with unverified results)")
    if a.size == 0:
        return _EMPTY
    fn = {"mean": np.mean, "median": np.median}.get(statistic)
    if fn is None:
        raise ValueError(f"statistic must be 'mean' or 'median', got {statistic!r}")
    d = a - b
    lo, hi = _interval(d[:, None], lambda v: fn(v[..., 0], axis=1), seed, n_boot, level)
    return PairedStat(float(fn(d)), lo, hi, wilcoxon_p(d), int(d.size))


def _ratios(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore", invalid="ignore"):
        r = a / b
    both_inf = np.isinf(a) & np.isinf(b)
    both_zero = (a == 0) & (b == 0)
    r[both_inf | both_zero] = 1.0
    r[np.isfinite(a) & np.isinf(b)] = 0.0
    r[np.isinf(a) & np.isfinite(b)] = np.inf
    return r


def paired_ratio(a, b, *, seed: int, n_boot: int, level: float) -> PairedStat:
    """Median of the per-pair ratios ``a / b`` (n,) with its bootstrap interval and the
    Wilcoxon p-value of the log-ratios (unverified sides as in the module docstring;
    values must be >= 0)."""
    a, b = _pair(a, b)
    if a.size == 0:
        return _EMPTY
    if (a < 0).any() or (b < 0).any():
        raise ValueError("paired_ratio needs non-negative values")
    r = _ratios(a, b)
    lo, hi = _interval(r[:, None], lambda v: np.median(v[..., 0], axis=1), seed, n_boot, level)
    fa, fb = finite_for_ranks(a, b)
    tiny = np.finfo(float).tiny
    p = wilcoxon_p(np.log(np.maximum(fa, tiny)) - np.log(np.maximum(fb, tiny)))
    return PairedStat(float(np.median(r)), lo, hi, p, int(r.size))


def win_rate(a, b, *, seed: int, n_boot: int, level: float, tol: float = 1e-9) -> PairedStat:
    """Share of pairs where ``a`` is lower than ``b`` by more than ``tol`` (a tie or a loss is
    no win), with its bootstrap interval and the Wilcoxon p-value of ``a - b``
    (``+inf`` = unverified, as in the module docstring)."""
    a, b = _pair(a, b)
    if a.size == 0:
        return _EMPTY
    fa, fb = finite_for_ranks(a, b)
    win = ((np.isfinite(a) & np.isinf(b)) | (fa < fb - tol)).astype(float)
    win[np.isinf(a)] = 0.0
    lo, hi = _interval(win[:, None], lambda v: np.mean(v[..., 0], axis=1), seed, n_boot, level)
    return PairedStat(float(np.mean(win)), lo, hi, wilcoxon_p(fa - fb), int(win.size))


def ratio_of_medians(a, b, *, seed: int, n_boot: int, level: float) -> PairedStat:
    """``median(a) / median(b)`` of paired samples (n,) with its paired-bootstrap interval (the
    pairs resampled together) and the Wilcoxon p-value of ``log(a / b)``; e.g. a speed-up of
    median runtimes. Values must be > 0 (``+inf`` allowed)."""
    a, b = _pair(a, b)
    if a.size == 0:
        return _EMPTY
    if (a <= 0).any() or (b <= 0).any():
        raise ValueError("ratio_of_medians needs positive values")
    v = np.stack([a, b], axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        lo, hi = _interval(v, lambda s: np.median(s[..., 0], axis=1) / np.median(s[..., 1], axis=1),
                           seed, n_boot, level)
        est = float(np.median(a) / np.median(b))
    fa, fb = finite_for_ranks(a, b)
    return PairedStat(est, lo, hi, wilcoxon_p(np.log(fa) - np.log(fb)), int(a.size))
