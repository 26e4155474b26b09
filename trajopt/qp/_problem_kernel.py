"""The compiled (numba, cached) input scan of ``MinDerivativeProblem``: one pass over the
waypoints and durations in place of three numpy reductions, whose fixed cost is larger than
a closed-form solve of ten segments. This module only computes; problem.py words the
errors."""

from __future__ import annotations

from math import isfinite

import numpy as np
from numba import njit

OK, WAYPOINT_NOT_FINITE, DURATION_NOT_FINITE, DURATION_NOT_POSITIVE = 0, 1, 2, 3
"""Fault kinds returned by :func:`first_fault`."""


@njit(cache=True)
def first_fault(waypoints: np.ndarray, durations: np.ndarray) -> tuple[int, int]:
    """(kind, index) of the first fault: a non-finite value in waypoints (M + 1, 3) (index
    the row), then in durations (M,), then a duration <= 0; (OK, -1) when there is none."""
    for i in range(waypoints.shape[0]):
        for a in range(waypoints.shape[1]):
            if not isfinite(waypoints[i, a]):
                return WAYPOINT_NOT_FINITE, i
    for i in range(durations.shape[0]):
        if not isfinite(durations[i]):
            return DURATION_NOT_FINITE, i
    for i in range(durations.shape[0]):
        if durations[i] <= 0.0:
            return DURATION_NOT_POSITIVE, i
    return OK, -1
