"""Compiled (numba, cached) evaluation of a piecewise polynomial's flat outputs at many
times (``PiecewisePolynomial.flat_rows``): the same Horner steps as its numpy evaluation,
without the (N, n, 4) gather per order. This module only computes."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def flat_rows_kernel(breaks, duration, d0, d1, d2, d3, d4, t, out):
    """Fill out (N, 17) with position, velocity, acceleration, jerk, snap (3 each), yaw and
    yaw rate at the times t (N,), s: d0..d4 (S, n_k, 4) the pieces' coefficients of each
    derivative (ascending powers of the time into the piece), breaks (S + 1,) s; times are
    clipped into [0, duration], derivatives above order 0 are zero outside it."""
    S = breaks.shape[0] - 1
    for i in range(t.shape[0]):
        ti = t[i]
        tc = min(max(ti, 0.0), duration)
        seg = min(max(np.searchsorted(breaks, tc, side="right") - 1, 0), S - 1)
        tau = tc - breaks[seg]
        outside = ti < 0.0 or ti > duration
        for k, dc in enumerate((d0, d1, d2, d3, d4)):
            n = dc.shape[1]
            for a in range(4):
                v = dc[seg, n - 1, a]
                for m in range(n - 2, -1, -1):
                    v = v * tau + dc[seg, m, a]
                if k > 0 and outside:
                    v = 0.0
                if a < 3:
                    out[i, 3 * k + a] = v
                elif k < 2:
                    out[i, 15 + k] = v
