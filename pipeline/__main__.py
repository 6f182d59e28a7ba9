"""``python -m pipeline``: see :mod:`pipeline.cli`."""
import os

# One BLAS/OpenMP thread per process: 2 cores, and solvers parallelise with processes.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from .cli import main  # noqa: E402

raise SystemExit(main())
