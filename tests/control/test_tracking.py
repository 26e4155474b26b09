"""Trackable trajectories: retimed until quadlab's and RotorPy's controllers keep the margin."""

from __future__ import annotations

import numpy as np
import pytest
from quadlab.control import ControlError, simulate
from quadlab.control.controller import rotorpy_default_controller
from quadlab.control.tracking import retime_until_tracked, tracking_controllers
from quadlab.experiments.pipeline import AGGRESSIVE_LIMITS, BOUND_RATIO, make_trajectory
from quadlab.experiments.trackable import HEADROOM_WINDOWS
from quadlab.maps import load_world
from quadlab.trajopt import TrajoptError
from quadlab.trajopt.limits import check_limits
from quadlab.trajopt.phase_plane import phase_plane_bound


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


def test_trackable_candidates_on_a_lab_leg():
    """make_trajectory(trackable_by=...) returns the candidate the first controller flies
    fastest, and says which it is; every named controller keeps the margin in the bounds."""
    w = load_world("lab_maze_1")
    res = make_trajectory(w, "min-snap", optimize_time=True, trackable_by=("report", "rotorpy"))
    s = res.summary()
    assert res.kind in ("min-snap-trackable", "min-jerk-trackable")
    assert s["objective"] == res.kind.removesuffix("-trackable") and res.check.ok
    for name, f in s["tracking_flights"].items():
        assert f["status"] == "completed" and f["min_clearance"] >= 0.25, name
    again = simulate(res.trajectory, w).summary()
    assert again["flight_time"] == pytest.approx(s["tracking_flights"]["report"]["flight_time"])
    assert check_limits(res.trajectory, AGGRESSIVE_LIMITS).ok
    bound = phase_plane_bound(res.trajectory, AGGRESSIVE_LIMITS.thrust_accel)
    assert s["time_optimal_bound"] == pytest.approx(bound)
    assert s["flight_over_bound"] == pytest.approx(again["flight_time"] / bound)
    assert 1.0 < s["flight_over_bound"] <= BOUND_RATIO  # within the bar preferred
    assert s["headroom"] in HEADROOM_WINDOWS
    # the headline claim in the quick subset: RotorPy's own SE3Control in RotorPy's own
    # simulator flies it keeping the margin inside the room
    from quadlab.control.rotorpy_adapter import fly_in_rotorpy

    x = fly_in_rotorpy(res.trajectory, w, sim_rate=500.0, safety_margin=0.0)["state"]["x"]
    assert w.segment_clearance(x[:-1], x[1:]).min() >= 0.25
    assert np.all(w.contains(x)) and np.linalg.norm(x[-1] - w.goal) < 0.1


def test_bound_ratio_below_one_is_refused():
    w = load_world("lab_maze_1")
    with pytest.raises(TrajoptError, match="bound_ratio must be >= 1"):
        make_trajectory(
            w, "min-snap", optimize_time=True, trackable_by=("report",), bound_ratio=0.9
        )


# quadlab's flight time (s) each map must beat, the targets: 13.2 s / 2.5 on
# test_maze, the report's settings / 2.5 on the lab legs (5.758, 4.286 and 6.776 s flown by
# the report's controller; trackable_report measures them). Measured: 4.40, 2.294, 1.44,
# 2.65 s.
FLIGHT_TIME_BOUND = {
    "test_maze": 5.3,
    "maze_2022_1": 5.758 / 2.5,
    "maze_2022_2": 4.286 / 2.5,
    "maze_2022_3": 6.776 / 2.5,
}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(FLIGHT_TIME_BOUND))
def test_trackable_trajectories_fly_safely_in_rotorpy_with_its_own_controller(shared_map, name):
    """The issue's course and lab legs: the trackable optimised trajectory keeps 0.25 m when
    RotorPy's SE3Control (default gains) flies it in RotorPy's simulator, inside the bounds,
    and when quadlab's controller flies it in quadlab's; the exact clearance of the flown
    polyline is judged."""
    from quadlab.control.rotorpy_adapter import fly_in_rotorpy

    w = load_world(shared_map(f"{name}.json"))
    res = make_trajectory(w, "min-snap", optimize_time=True, trackable_by=("report", "rotorpy"))
    assert res.check.ok
    flown = fly_in_rotorpy(res.trajectory, w, sim_rate=500.0, safety_margin=0.0)
    x = flown["state"]["x"]
    assert "COLLISION" not in str(flown["exit"]).upper()  # RotorPy's: an obstacle or the bounds
    assert w.segment_clearance(x[:-1], x[1:]).min() >= 0.25 and np.all(w.contains(x))
    np.testing.assert_allclose(x[-1], w.goal, atol=0.1)
    ours = simulate(res.trajectory, w).summary()
    assert ours["success"] and ours["min_clearance"] >= 0.25
    assert ours["flight_time"] <= FLIGHT_TIME_BOUND[name]
    # the 1.5x: flight time over the time-optimal bound along the same path
    bound = phase_plane_bound(res.trajectory, AGGRESSIVE_LIMITS.thrust_accel)
    assert ours["flight_time"] / bound <= 1.5


def test_trackable_in_a_firmware_loop_named_first(firmware):
    """A firmware loop may come first in ``trackable_by``: the direct loop's controllers
    rank the candidates, then every loop flies the best; planned against the firmware's
    thrust ceiling (0.48 N for 30 g)."""
    w = load_world("empty_room")
    res = make_trajectory(w, "min-snap", optimize_time=True, trackable_by=("onboard:lee", "report"))
    s = res.summary()
    assert set(s["tracking_flights"]) == {"onboard:lee", "report"}
    assert s["tracking_setups"]["onboard:lee"] == {"loop": "onboard", "controller": "lee"}
    assert res.limits.max_thrust_accel == pytest.approx(0.48 / 0.030)
    for name, f in s["tracking_flights"].items():
        assert f["status"] == "completed", name
