"""Many flights at once, for Monte-Carlo studies: serial or in parallel processes."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from quadlab.control.errors import ControlError
from quadlab.control.simulator import FlightLog, simulate
from quadlab.control.worker_pool import worker_pool


def _run(job: dict[str, Any]) -> FlightLog:
    job = dict(job)
    if "setup" in job:  # one of the lab's loops (control.loops)
        from quadlab.control.loops import fly

        return fly(job.pop("trajectory"), job.pop("world", None), job.pop("setup"), **job)
    return simulate(job.pop("trajectory"), job.pop("world", None), **job)


def simulate_batch(jobs: Sequence[dict[str, Any]], processes: int = 1) -> list[FlightLog]:
    """Fly every job (a dict of ``simulate`` arguments with ``trajectory`` and ``world``).

    Args:
        jobs: the flights; a job with a ``setup`` (``control.loops.FlightSetup``) is flown
            in that loop by ``loops.fly`` (its other keys are ``fly``'s arguments).
        processes: worker processes (1: in this process). Results keep the jobs' order and
            are identical either way (every random draw is seeded per job).
    """
    if processes < 1:
        raise ControlError(f"processes must be >= 1, got {processes}")
    for i, j in enumerate(jobs):
        if "trajectory" not in j:
            raise ControlError(f"jobs[{i}] has no 'trajectory'")
    if processes == 1 or len(jobs) < 2:
        return [_run(j) for j in jobs]
    with worker_pool(processes) as pool:
        return list(pool.map(_run, jobs, chunksize=max(1, len(jobs) // (4 * processes))))
