"""The exact-ball time-optimal bound: closed forms on straight paths, agreement with toppra's
relaxed bound, and never above a trajectory that keeps the thrust limit."""

from __future__ import annotations

import numpy as np
import pytest
from quadlab.trajopt import PiecewisePolynomial, TrajoptError, min_snap
from quadlab.trajopt.limits import GRAVITY, DynamicLimits, scale_to_limits
from quadlab.trajopt.phase_plane import max_velocity_curve, phase_plane_bound

F = 15.0


def test_horizontal_line_is_bang_bang_at_the_tilted_thrust():
    tr = min_snap(np.array([[0, 0, 1], [4, 0, 1]], float), speed=1.0)
    a = np.sqrt(F**2 - GRAVITY**2)  # the most horizontal acceleration the thrust leaves
    assert phase_plane_bound(tr, F) == pytest.approx(2 * np.sqrt(4.0 / a), rel=1e-4)


def test_vertical_climb_accelerates_at_f_minus_g_and_brakes_at_f_plus_g():
    """The ball ||a + g e_z|| <= F allows braking a climb at F + g (thrust pointing down)."""
    tr = min_snap(np.array([[0, 0, 1], [0, 0, 3]], float), speed=1.0)
    up, down = F - GRAVITY, F + GRAVITY
    d_up = 2.0 * down / (up + down)  # up * d_up = down * d_down, d_up + d_down = 2 m
    expected = np.sqrt(2 * d_up / up) + np.sqrt(2 * (2.0 - d_up) / down)
    assert phase_plane_bound(tr, F) == pytest.approx(expected, rel=1e-4)


@pytest.fixture(scope="module")
def curved():
    w = np.array([[0, 0, 1], [2, 1, 1], [3, -1, 1.5], [5, 0, 1], [5, 2, 0.8]], float)
    lim = DynamicLimits(thrust_fraction=0.8)
    return scale_to_limits(min_snap(w, speed=1.0), lim)[0], lim


def test_converges_with_the_grid(curved):
    tr, lim = curved
    b = [phase_plane_bound(tr, lim.thrust_accel, n) for n in (1000, 2000, 8000)]
    assert b[0] == pytest.approx(b[2], rel=1e-3) and b[1] == pytest.approx(b[2], rel=5e-4)


def test_never_above_a_trajectory_within_the_thrust_limit(curved):
    tr, lim = curved
    b = phase_plane_bound(tr, lim.thrust_accel)
    assert 1.0 < tr.duration / b < 2.0  # measured 1.47


def test_tighter_than_toppra_outer_polytope(curved):
    """toppra relaxes the ball to 26 tangent planes, so its bound can only be lower (to its
    own discretisation error); measured 1.6 % lower here."""
    from quadlab.trajopt.topp import time_optimal_bound

    tr, lim = curved
    ours = phase_plane_bound(tr, lim.thrust_accel)
    theirs = time_optimal_bound(tr, lim.thrust_accel)
    assert theirs * 0.995 <= ours <= theirs * 1.05


def test_max_velocity_curve_at_a_circle():
    """On a horizontal circle of radius r the speed is limited by the thrust's horizontal
    share: v^2 / r = sqrt(F^2 - g^2)."""
    r = 0.5
    dq = np.array([[0.0, 1.0, 0.0]])
    ddq = np.array([[-1.0 / r, 0.0, 0.0]])
    x = max_velocity_curve(dq, ddq, F)
    assert x[0] == pytest.approx(r * np.sqrt(F**2 - GRAVITY**2), rel=1e-12)


def test_bad_input_is_refused(curved):
    tr, _ = curved
    with pytest.raises(TrajoptError, match="cannot hold the weight"):
        phase_plane_bound(tr, 9.0)
    with pytest.raises(TrajoptError, match="gridpoints must be >= 10"):
        phase_plane_bound(tr, F, gridpoints=3)
    coeffs = np.zeros((1, 8, 4))
    coeffs[0, 0, :3] = 1.0  # hovers at (1, 1, 1) for 2 s
    still = PiecewisePolynomial(np.array([0.0, 2.0]), coeffs)
    with pytest.raises(TrajoptError, match="no length"):
        phase_plane_bound(still, F)
