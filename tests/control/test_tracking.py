"""Trackable trajectories: retimed until quadlab's and RotorPy's controllers keep the margin."""

from __future__ import annotations

import numpy as np
import pytest
from quadlab.control import ControlError, simulate
from quadlab.control.tracking import (
    retime_until_tracked,
    rotorpy_default_controller,
    tracking_controllers,
)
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
    with pytest.raises(ControlError, match="unknown controller 'pid'"):
        tracking_controllers(("pid",))
    with pytest.raises(ControlError, match="shrink"):
        retime_until_tracked(tr, w, tracking_controllers(("report",)), shrink=1.5)
    with pytest.raises(ControlError, match="at least one"):
        retime_until_tracked(tr, w, {})
    with pytest.raises(ControlError, match="no retiming in 1 rounds"):
        retime_until_tracked(tr, w, tracking_controllers(("rotorpy",)), max_rounds=1)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["test_maze", "maze_2022_1", "maze_2022_2", "maze_2022_3"])
def test_trackable_trajectories_fly_safely_in_rotorpy_with_its_own_controller(shared_map, name):
    """The issue's course and lab legs: the trackable optimised min snap keeps 0.25 m when
    RotorPy's SE3Control (default gains) flies it in RotorPy's simulator, and when quadlab's
    controller flies it in quadlab's; the exact clearance of the flown polyline is judged."""
    pytest.importorskip("rotorpy")
    from quadlab.control.rotorpy_adapter import fly_in_rotorpy

    w = load_world(shared_map(f"{name}.json"))
    res = make_trajectory(w, "min-snap", optimize_time=True, trackable_by=("report", "rotorpy"))
    assert res.check.ok
    x = fly_in_rotorpy(res.trajectory, w, sim_rate=500.0, safety_margin=0.0)["state"]["x"]
    assert w.segment_clearance(x[:-1], x[1:]).min() >= 0.25
    np.testing.assert_allclose(x[-1], w.goal, atol=0.1)
    ours = simulate(res.trajectory, w).summary()
    assert ours["success"] and ours["min_clearance"] >= 0.25
