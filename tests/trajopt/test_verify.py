"""Trajectory margin checks: the speed bound is rigorous and thin walls are caught."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from quadlab.maps import world_from_dict
from quadlab.trajopt import PiecewisePolynomial, min_snap
from quadlab.trajopt.verify import speed_bound, verification_samples, verify_trajectory


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 6), st.integers(1, 7))
def test_speed_bound_is_an_upper_bound(seed, segments, degree):
    rng = np.random.default_rng(seed)
    breaks = np.concatenate([[0.0], np.cumsum(rng.uniform(0.1, 3.0, segments))])
    tr = PiecewisePolynomial(breaks, rng.normal(0, 2, (segments, degree + 1, 4)))
    bound = speed_bound(tr)
    for i in range(segments):
        t = np.linspace(breaks[i], breaks[i + 1], 2001)[:-1]  # the end belongs to the next one
        assert np.linalg.norm(tr(t, 1), axis=1).max() <= bound[i] * (1 + 1e-9) + 1e-12


def test_sample_spacing_bounds_the_arc_length():
    tr = min_snap(np.array([[0, 0, 1], [2, 1, 1], [3, -1, 2]], float), speed=2.0)
    t, _ = verification_samples(tr, spacing=0.01)
    fine = np.linspace(0, tr.duration, 200_001)
    v = np.linalg.norm(tr(fine, 1), axis=1)
    arc = np.concatenate([[0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(fine))])
    assert np.diff(np.interp(t, fine, arc)).max() <= 0.01 + 1e-6


def test_a_2cm_wall_between_samples_is_caught():
    wall = world_from_dict(
        {
            "bounds": {"extents": [0, 4, 0, 2, 0, 2]},
            "blocks": [{"extents": [2.0, 2.02, 0, 2, 0, 2]}],
        }
    )
    tr = min_snap(np.array([[0.5, 1, 1], [3.5, 1, 1]], float), speed=3.0)
    res = verify_trajectory(wall, tr, margin=0.0)
    assert not res.ok and res.min_clearance < 0
    clear = min_snap(np.array([[0.5, 1, 1], [1.5, 1, 1]], float), speed=3.0)
    assert verify_trajectory(wall, clear, margin=0.25).ok
