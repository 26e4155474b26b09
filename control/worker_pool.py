"""Worker processes for quadlab's parallel flights, fits and sweeps, each with one BLAS
thread.

numpy's and scipy's OpenBLAS start one thread per core in every process, and an idle
OpenBLAS thread spins before it sleeps. Two processes side by side on this 2-core machine
then run four spinning threads on two cores: the flight-ready loop (scipy's L-BFGS-B, the
certificate's flights) of four lab legs in two processes took 42.4 s of process time with
the default threads and 8.5 s with one BLAS thread each, and the flight-ready tests under
``pytest -n 2`` 17.0 s against 10.5 s; one process alone was no slower with one thread
(lab_maze_3: 1.12 s against 1.19 s). quadlab's matrices are small (MINCO's band, a
piece's control points), so nothing it computes gains from BLAS threads. An OpenBLAS
reads its thread count from the environment when it is loaded, so a library loaded later
(scipy's own OpenBLAS is loaded on its first import) and any child process follow
``OPENBLAS_NUM_THREADS``; threadpoolctl (by the joblib / scikit-learn maintainers) sets the
libraries already loaded at run time.
"""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor

BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
"""The environment variables the BLAS builds numpy and scipy ship with read at load time."""


def one_blas_thread() -> None:
    """Limit this process's BLAS libraries (numpy's, scipy's) to one thread each, for the
    rest of its life, those loaded later and its children too: for worker processes and
    for a process that owns its run (the command line, a test session)."""
    from threadpoolctl import threadpool_limits

    for name in BLAS_THREAD_VARIABLES:
        os.environ[name] = "1"
    threadpool_limits(1, user_api="blas")


def worker_pool(processes: int) -> ProcessPoolExecutor:
    """A ProcessPoolExecutor of ``processes`` workers, each with one BLAS thread."""
    return ProcessPoolExecutor(max_workers=processes, initializer=one_blas_thread)
