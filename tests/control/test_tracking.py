"""Trackable trajectories: retimed until quadlab's and RotorPy's controllers keep the margin."""

from __future__ import annotations

import numpy as np
import pytest
from quadlab.control import ControlError, simulate
from quadlab.control.controller import rotorpy_default_controller
from quadlab.control.tracking import retime_until_tracked, tracking_controllers
from quadlab.experiments.pipeline import AGGRESSIVE_LIMITS, make_trajectory
from quadlab.maps import load_world
from quadlab.trajopt.limits import check_limits


@pytest.fixture(scope="module")
def lab_leg():
    w = load_world("lab_maze_1")
    return w, make_trajectory(w, "min-snap", optimize_time=True).trajectory


def test_rotorpy_law_cuts_the_optimised_corner_and_retiming_fixes_it(lab_leg):
    w, tr = lab_leg
    before = simulate(tr, w, controller=rotorpy_default_controller(), robot_radius=0.0)
    assert before.min_clearance < 0.25  # the lag of a controller without rate feedforward
    out = retime_until_tracked(
        tr, w, tracking_controllers(("report", "rotorpy")), 0.25, limits=AGGRESSIVE_LIMITS
    )
    assert out.rounds >= 1 and out.slowdown > 1.0
    assert out.margin_check.ok and out.margin_check.min_clearance >= 0.25
    assert check_limits(out.trajectory, AGGRESSIVE_LIMITS).ok
    for name, f in out.flights.items():
        assert f["success"], name
        assert f["min_clearance"] >= 0.25, name
    # re-fly independently with the normal contact radius: no contact, goal reached
    again = simulate(out.trajectory, w, controller=rotorpy_default_controller())
    assert again.status == "completed" and again.min_clearance >= 0.25
    np.testing.assert_allclose(out.trajectory(out.trajectory.duration), tr(tr.duration), atol=1e-9)


def test_a_trajectory_already_tracked_is_returned_unchanged():
    w = load_world("empty_room")
    tr = make_trajectory(w, "min-snap", optimize_time=True).trajectory
    out = retime_until_tracked(tr, w, tracking_controllers(("report", "rotorpy")))
    assert out.rounds == 0 and out.trajectory is tr and out.slowdown == 1.0


def test_bad_settings_are_refused(lab_leg):
    w, tr = lab_leg
    with pytest.raises(ControlError, match="controller 'bogus' cannot fly the direct loop"):
        tracking_controllers(("bogus",))
    with pytest.raises(ControlError, match="unknown loop 'sideways'"):
        tracking_controllers(("sideways:report",))
    with pytest.raises(ControlError, match="controller 'lee' cannot fly the offboard loop"):
        tracking_controllers(("offboard:lee",))
    with pytest.raises(ControlError, match="shrink"):
        retime_until_tracked(tr, w, tracking_controllers(("report",)), shrink=1.5)
    with pytest.raises(ControlError, match="at least one"):
        retime_until_tracked(tr, w, {})
    with pytest.raises(ControlError, match="no retiming in 1 rounds"):
        retime_until_tracked(tr, w, tracking_controllers(("rotorpy",)), max_rounds=1)


def test_leaving_the_bounds_counts_as_a_failed_flight():
    """The goal is 0.15 m from the room's end wall: RotorPy's controller overshoots it by
    far more at full speed (no obstacle nearby, so only the bounds catch it)."""
    from quadlab.maps import world_from_dict

    w = world_from_dict(
        {
            "bounds": {"extents": [0, 4, 0, 1, 0, 2]},
            "blocks": [],
            "start": [0.5, 0.5, 1.0],
            "goal": [3.85, 0.5, 1.0],
        }
    )
    tr = make_trajectory(w, "min-snap", optimize_time=True).trajectory
    before = simulate(tr, w, controller=rotorpy_default_controller(), robot_radius=0.0)
    assert not np.all(w.contains(before.positions)) and before.min_clearance == np.inf
    out = retime_until_tracked(
        tr, w, tracking_controllers(("report", "rotorpy")), limits=AGGRESSIVE_LIMITS
    )
    assert out.rounds >= 1 and out.slowdown > 1.0
    assert not any(f["left_bounds"] for f in out.flights.values())
    again = simulate(out.trajectory, w, controller=rotorpy_default_controller(), robot_radius=0.0)
    assert np.all(w.contains(again.positions))
