"""Objective at scale: posterior trace for n measurements and m test points.

Prints the time of :func:`pipeline.core.gp.posterior_trace` against the plain dense
Cholesky solve it replaces, on a small map (every test point near the route) and a
large one (a 40-unit map: most test points far from the route), and the time of
re-scoring one moved segment with :class:`pipeline.core.gp.IncrementalTrace`
against a full re-evaluation. One BLAS thread. Usage::

    python benchmarks/bench_gp.py [--n 1000] [--m 2000] [--repeats 3]
"""
from __future__ import annotations

import argparse
import os
import time

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import numpy as np  # noqa: E402
from scipy.linalg import cho_factor, solve_triangular  # noqa: E402

from pipeline.core.gp import IncrementalTrace, SEKernel, active_test_points, posterior_trace  # noqa: E402


def dense(kernel, x, t, w):
    """The evaluator before screening: Cholesky of the noisy Gram matrix, one triangular solve."""
    kxx = kernel(x, x)
    kxx[np.diag_indices_from(kxx)] += kernel.noise_variance
    c, low = cho_factor(kxx, lower=True, check_finite=False)
    v = solve_triangular(c, kernel(x, t), lower=low, check_finite=False)
    return float(w.sum() * kernel.variance - np.sum(v * v, axis=0) @ w)


def best(f, repeats):
    out, val = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        val = f()
        out.append(time.perf_counter() - t0)
    return min(out), val


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--m", type=int, default=2000)
    ap.add_argument("--segments", type=int, default=10)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    rng = np.random.default_rng(0)
    k = SEKernel(0.35, 10.0, 0.1)
    print(f"load average {os.getloadavg()[0]:.2f}; n={a.n} measurements, m={a.m} test points")
    for name, size in (("small map 3.5", 3.5), ("large map 40", 40.0)):
        s = np.linspace(0, 1, a.n)
        x = np.column_stack([size * s, size / 2 + size / 8 * np.sin(6 * s)])
        t = rng.uniform(0, size, (a.m, 2))
        w = rng.uniform(0.5, 2.0, a.m)
        t_new, j_new = best(lambda: posterior_trace(k, x, t, w), a.repeats)
        t_old, j_old = best(lambda: dense(k, x, t, w), a.repeats)
        near = active_test_points(k, x, t).mean()
        print(f"{name}: posterior_trace {t_new:.3f} s, dense {t_old:.3f} s ({t_old / t_new:.1f}x), "
              f"near test points {near:.0%}, rel. difference {abs(j_new - j_old) / abs(j_old):.1e}")
        seg = a.n // a.segments
        inc = IncrementalTrace(k, t, w, capacity=a.n).push(x[:-seg])
        moved = x[-seg:] + rng.normal(scale=0.05, size=(seg, 2))
        t_inc, j_inc = best(lambda: inc.trace_with(moved), a.repeats)
        j_full = dense(k, np.vstack([x[:-seg], moved]), t, w)
        print(f"  one segment of {seg} samples moved: IncrementalTrace {t_inc:.3f} s vs full {t_old:.3f} s "
              f"({t_old / t_inc:.1f}x), rel. difference {abs(j_inc - j_full) / abs(j_full):.1e}")


if __name__ == "__main__":
    main()
