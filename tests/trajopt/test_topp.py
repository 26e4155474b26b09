"""The time-optimal bound (toppra) is a lower bound and behaves as physics says."""

from __future__ import annotations

import numpy as np
from quadlab.trajopt import min_snap
from quadlab.trajopt.limits import DynamicLimits, scale_to_limits


def test_straight_line_bound_matches_bang_bang():
    from quadlab.trajopt.topp import time_optimal_bound

    tr = min_snap(np.array([[0, 0, 1], [4, 0, 1]], float), speed=1.0)
    f = 15.0
    a_lat = np.sqrt(f**2 - 9.81**2)
    # the outer polytope allows up to |a + g| <= f along every one of its faces; the
    # bound can only be faster than the true bang-bang time 2 sqrt(d / a_lat)
    b = time_optimal_bound(tr, f)
    assert b <= 2 * np.sqrt(4.0 / a_lat) * 1.01
    assert (
        b >= 2 * np.sqrt(4.0 / (f * np.sqrt(2))) * 0.99
    )  # faces at 45 degrees reach at most sqrt(2) f


def test_scaled_trajectories_are_never_faster_than_the_bound():
    from quadlab.trajopt.topp import time_optimal_bound

    w = np.array([[0, 0, 1], [2, 1, 1], [3, -1, 1.5], [5, 0, 1]], float)
    lim = DynamicLimits(thrust_fraction=0.8)
    tr, _ = scale_to_limits(min_snap(w, speed=1.0), lim)
    b = time_optimal_bound(tr, lim.thrust_accel)
    assert 1.0 <= tr.duration / b < 2.5
