"""Worker processes run one BLAS thread (control.worker_pool): two side by side on two
cores otherwise spin four."""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor

import pytest


def _blas_threads(_: int = 0) -> list[int]:
    import scipy.linalg  # noqa: F401  (scipy's own OpenBLAS, loaded in the worker if not yet)
    from threadpoolctl import threadpool_info

    return [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]


def test_a_worker_and_the_libraries_it_loads_run_one_blas_thread(monkeypatch):
    """With this process's BLAS at two threads and no limit in the environment (as outside
    the test session, which limits itself), a plain pool's workers run two and
    worker_pool's one, in every BLAS library."""
    from quadlab.control.worker_pool import BLAS_THREAD_VARIABLES, worker_pool
    from threadpoolctl import threadpool_limits

    for name in BLAS_THREAD_VARIABLES:
        monkeypatch.delenv(name, raising=False)
    with threadpool_limits(2, user_api="blas"):
        with ProcessPoolExecutor(1) as pool:
            plain = pool.submit(_blas_threads).result()
        if set(plain) != {2}:
            pytest.skip(f"this machine's BLAS does not run two threads here: {plain}")
        with worker_pool(2) as pool:
            counts = list(pool.map(_blas_threads, range(2)))
    assert all(c and set(c) == {1} for c in counts), counts
