"""Non-uniform retiming keeps the geometry and sets the pace."""

from __future__ import annotations

import numpy as np
import pytest
from quadlab.trajopt import TrajoptError, min_snap
from quadlab.trajopt.retime import retime, retime_map


@pytest.fixture(scope="module")
def traj():
    w = np.array([[0, 0, 1], [2, 0, 1], [2, 2, 1.5], [0, 3, 1]], float)
    return min_snap(w, speed=1.5)


def test_unit_speed_reproduces_the_trajectory(traj):
    grid = np.linspace(0, traj.duration, 801)
    out = retime(traj, grid, np.ones_like(grid), knot_spacing=0.1)
    assert out.duration == pytest.approx(traj.duration, rel=1e-12)
    t = np.linspace(0, traj.duration, 997)
    # pinned every 0.1 s: the refit departs from the original by well under a millimetre
    assert np.abs(out(t) - traj(t)).max() < 1e-3


def test_half_speed_doubles_the_time_and_keeps_the_path(traj):
    grid = np.linspace(0, traj.duration, 801)
    out = retime(traj, grid, np.full_like(grid, 0.5), knot_spacing=0.1)
    assert out.duration == pytest.approx(2 * traj.duration, rel=1e-12)
    t = np.linspace(0, traj.duration, 301)
    assert np.abs(out(2 * t) - traj(t)).max() < 1e-3
    np.testing.assert_allclose(out(out.duration, 1), 0.0, atol=1e-9)  # still at rest at the end


def test_local_slowdown_adds_the_integral_of_the_stretch(traj):
    grid = np.linspace(0, traj.duration, 2001)
    speed = np.where((grid > 1.0) & (grid < 2.0), 0.5, 1.0)
    t_new = retime_map(grid, speed)
    # 1 s of reference time at half speed takes 2 s (trapezoid edges: one grid step)
    assert t_new[-1] - traj.duration == pytest.approx(1.0, abs=2 * (grid[1] - grid[0]))
    out = retime(traj, grid, speed)
    assert out.duration == pytest.approx(t_new[-1], rel=1e-12)


def test_a_strong_slowdown_keeps_knots_close_in_the_new_time(traj):
    from quadlab.trajopt.retime import MAX_GAP

    grid = np.linspace(0, traj.duration, 2001)
    ramp = np.clip(np.minimum(grid - 0.8, 2.2 - grid) / 0.4, 0.0, 1.0)
    speed = 1.0 - 0.9 * (0.5 - 0.5 * np.cos(np.pi * ramp))  # a smooth dip to 0.1
    out = retime(traj, grid, speed, knot_spacing=0.15)
    assert np.diff(out.breaks).max() <= MAX_GAP * 0.15 + 1e-9
    # the slowed stretch still follows the original curve: within 5 mm of it (knots 0.15 s
    # of tau apart, 1.46 s of new time in the dip, would leave it by 11 cm)
    t_new = retime_map(grid, speed)
    got = out(np.interp(np.linspace(0.8, 2.2, 281), grid, t_new))
    ref = traj(np.linspace(0.6, 2.4, 6001))
    assert np.linalg.norm(got[:, None, :] - ref[None, :, :], axis=2).min(axis=1).max() < 5e-3


@pytest.mark.parametrize(
    "grid, speed, words",
    [
        (np.linspace(0, 1, 5), np.array([1, 1, 0, 1, 1.0]), "> 0"),
        (np.linspace(0, 1, 5), np.ones(4), "shapes"),
        (np.array([0, 0.5, 0.5, 1.0]), np.ones(4), "increase"),
    ],
)
def test_bad_profiles_are_refused(grid, speed, words):
    with pytest.raises(TrajoptError, match=words):
        retime_map(grid, speed)


def test_grid_must_span_the_trajectory(traj):
    grid = np.linspace(0, traj.duration / 2, 11)
    with pytest.raises(TrajoptError, match="span"):
        retime(traj, grid, np.ones_like(grid))
