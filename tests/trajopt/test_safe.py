"""Limits, time scaling, time allocation and the collision-safe minimum snap."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from quadlab.maps import load_world
from quadlab.planners import plan
from quadlab.trajopt import TrajoptError, min_snap
from quadlab.trajopt.limits import (
    CRAZYFLIE_MAX_THRUST_ACCEL,
    DynamicLimits,
    check_limits,
    flatness_profile,
    scale_time,
    scale_to_limits,
)
from quadlab.trajopt.safe import safe_min_snap
from quadlab.trajopt.time_allocation import (
    optimize_times,
    snap_cost_and_gradient,
    trapezoidal_times,
)
from quadlab.trajopt.verify import verify_trajectory

W = np.array([[0, 0, 1], [1.5, 0.5, 1.2], [3, 0, 1], [3.5, 1.5, 0.8]], dtype=float)


def test_crazyflie_thrust_figure():
    assert CRAZYFLIE_MAX_THRUST_ACCEL == pytest.approx(19.17, abs=0.01)
    with pytest.raises(TrajoptError, match="cannot even hold the weight"):
        DynamicLimits(thrust_fraction=0.5)
    with pytest.raises(TrajoptError, match="max_speed"):
        DynamicLimits(max_speed=0.0)


@settings(max_examples=25, deadline=None)
@given(st.floats(0.2, 5.0))
def test_time_scaling_keeps_the_path_and_scales_derivatives(k):
    tr = min_snap(W, speed=1.0)
    s = scale_time(tr, k)
    t = np.linspace(0, tr.duration, 50)
    np.testing.assert_allclose(s(t * k), tr(t), atol=1e-9)
    for order in (1, 2, 3):
        np.testing.assert_allclose(s(t * k, order), tr(t, order) / k**order, rtol=1e-7, atol=1e-9)


@settings(max_examples=10, deadline=None)
@given(st.floats(0.62, 1.0), st.floats(1.0, 6.0))
def test_scale_to_limits_never_breaks_a_limit(frac, vmax):
    lim = DynamicLimits(thrust_fraction=frac, max_speed=vmax)
    tr, _ = scale_to_limits(min_snap(W, speed=3.0), lim)
    rep = check_limits(tr, lim)
    assert rep.ok and rep.peak_thrust_ratio <= frac and rep.peak_speed <= vmax
    # and it is tight: 2 % faster breaks a limit
    assert not check_limits(scale_time(tr, 0.98), lim).ok


def test_flatness_profile_of_a_hover_and_a_turn():
    tr = min_snap(W, speed=1.0)
    prof = flatness_profile(tr, np.array([0.0]))
    assert prof["thrust"][0] == pytest.approx(9.81) and prof["tilt"][0] == pytest.approx(
        0.0, abs=1e-9
    )
    t = np.linspace(0, tr.duration, 400)
    a = tr(t, 2) + np.array([0.0, 0.0, 9.81])
    np.testing.assert_allclose(flatness_profile(tr, t)["thrust"], np.linalg.norm(a, axis=1))


def test_trapezoidal_times():
    w = np.array([[0, 0, 0], [10, 0, 0], [10, 0.5, 0]], dtype=float)
    t = trapezoidal_times(w, max_speed=2.0, max_accel=1.0)
    assert t[0] == pytest.approx(10 / 2 + 2 / 1)  # cruise segment
    assert t[1] == pytest.approx(2 * np.sqrt(0.5 / 1.0))  # triangular


def test_snap_gradient_matches_finite_differences():
    times = np.array([1.0, 1.3, 0.8])
    _, g, _ = snap_cost_and_gradient(W, times)
    h = 1e-6
    for i in range(3):
        tp, tm = times.copy(), times.copy()
        tp[i] += h
        tm[i] -= h
        fd = (snap_cost_and_gradient(W, tp)[0] - snap_cost_and_gradient(W, tm)[0]) / (2 * h)
        assert g[i] == pytest.approx(fd, rel=1e-5)


def test_optimized_times_lower_the_objective():
    t0 = np.array([1.0, 1.0, 1.0])
    t1 = optimize_times(W, t0)
    j0, _, _ = snap_cost_and_gradient(W, t0)
    j1, _, _ = snap_cost_and_gradient(W, t1)
    rho = t0.sum() / j0
    assert t1.sum() + rho * j1 < t0.sum() + rho * j0


@pytest.mark.parametrize(
    "name", ["lab_maze_1", "lab_maze_2", "lab_maze_3", "corridor_maze", "window_wall"]
)
def test_safe_min_snap_keeps_margin_and_limits(name):
    w = load_world(name)
    path = plan(w, margin=0.3, shortcut=True).path
    s = safe_min_snap(w, path, 0.28)
    assert s.margin_check.ok and s.report.ok
    assert verify_trajectory(w, s.trajectory, 0.28).ok
    assert s.trajectory.evaluate(0.0) == pytest.approx(w.start) and s.trajectory.evaluate(
        s.trajectory.duration
    ) == pytest.approx(w.goal)
    assert s.report.peak_thrust_ratio <= s.limits.thrust_fraction + 1e-9
    assert len(s.waypoints) == len(path) + s.inserted


def test_safe_min_snap_on_test_maze(shared_map):
    w = load_world(shared_map("test_maze.json"))
    plain = min_snap(plan(w, shortcut=True).path, speed=1.0)
    assert not verify_trajectory(
        w, plain, 0.25
    ).ok  # min snap through shortcut waypoints hits a wall
    s = safe_min_snap(w, plan(w, margin=0.3, shortcut=True).path, 0.28)
    assert s.margin_check.ok and s.inserted >= 1 and s.trajectory.duration < 6.0


def test_hurdle_window_with_reduced_margin():
    w = load_world("lab_maze_3")
    path = plan(w, margin=0.14, shortcut=True).path
    s = safe_min_snap(w, path, 0.12)
    t = np.linspace(0, s.trajectory.duration, 2000)
    p = s.trajectory(t)
    through = (np.abs(p[:, 0] - 1.42) < 0.05) & (p[:, 1] > -1.2) & (p[:, 1] < -0.4)
    assert through.any() and verify_trajectory(w, s.trajectory, 0.12).ok


def test_no_free_corridor_is_a_clear_error():
    w = load_world("lab_maze_3")
    with pytest.raises(TrajoptError, match="no free corridor"):
        safe_min_snap(w, np.array([w.start, w.goal]), 0.25)  # straight through the partition
    with pytest.raises(TrajoptError, match="allocation"):
        safe_min_snap(w, plan(w, shortcut=True).path, 0.25, allocation="magic")


def test_optimized_trajectories_keep_margin_and_limits_on_shared_course_and_lab_maps(shared_dir):
    from quadlab.experiments.pipeline import AGGRESSIVE_LIMITS, make_trajectory

    names = [
        "test_maze",
        "test_window",
        "test_over_under",
        "test_saw",
        "test_lab_1",
        "test_lab_2",
        "test_lab_3",
    ]
    names += [f"maze_20{y}_{i}" for y in (22, 24, 26) for i in (1, 2, 3)]
    for n in names:
        w = load_world(shared_dir / f"{n}.json")
        margin = w.margin if w.margin is not None else 0.25
        r = make_trajectory(w, "min-snap", margin=margin, optimize_time=True)
        assert r.check.ok and r.check.min_clearance >= margin, n
        assert verify_trajectory(w, r.trajectory, margin).ok, n
        assert check_limits(r.trajectory, AGGRESSIVE_LIMITS).ok, n


def _jerk_cost(traj, n: int = 20000) -> float:
    t = np.linspace(0.0, traj.duration, n)
    return float(np.trapezoid(np.sum(traj.evaluate(t, 3) ** 2, axis=1), t))


def test_minimum_jerk_order():
    w = load_world("lab_maze_1")
    path = plan(w, margin=0.3, shortcut=True).path
    s = safe_min_snap(w, path, 0.28, order=3)
    assert s.margin_check.ok and s.report.ok and s.summary()["objective"] == "min-jerk"
    tr = s.trajectory
    assert tr.degree == 5
    # the minimum-jerk optimum is C^4 at the free waypoints (2r - 2 = 4)
    for b in tr.breaks[1:-1]:
        for k in range(5):
            left, right = tr.evaluate(np.array([b - 1e-9]), k), tr.evaluate(np.array([b]), k)
            np.testing.assert_allclose(left, right, atol=1e-5 * max(1.0, np.abs(right).max()))
    # and has the least integral of squared jerk among trajectories through the same
    # waypoints at the same times (here: the minimum snap one), to quadrature accuracy
    from quadlab.trajopt.qp.problem import MinDerivativeProblem
    from quadlab.trajopt.qp.solve import solve

    snap = solve(MinDerivativeProblem(s.waypoints, tr.durations, 4)).trajectory
    jerk = solve(MinDerivativeProblem(s.waypoints, tr.durations, 3))
    assert jerk.cost == pytest.approx(_jerk_cost(tr), rel=1e-4)
    assert _jerk_cost(tr) < _jerk_cost(snap)
    with pytest.raises(TrajoptError, match="order must be one of"):
        safe_min_snap(w, path, 0.28, order=5)


def test_approach_waypoint_lies_on_the_last_segment():
    from quadlab.trajopt.safe import with_approach

    p = np.array([[0.0, 0, 1], [2.0, 0, 1], [2.0, 3.0, 1]])
    q = with_approach(p, 0.4)
    assert len(q) == 4
    np.testing.assert_allclose(q[2], [2.0, 2.6, 1.0], atol=1e-12)
    np.testing.assert_array_equal(with_approach(p, 2.5), p)  # 3 m segment: too short
    np.testing.assert_array_equal(with_approach(p, 0.0), p)
    with pytest.raises(TrajoptError, match="approach"):
        with_approach(p, -0.1)


def test_a_trajectory_that_bulges_out_of_the_bounds_gets_waypoints():
    from quadlab.maps import world_from_dict

    w = world_from_dict({"bounds": {"extents": [0, 3, 0, 1, 0, 1.0]}, "blocks": []})
    path = np.array([[0.5, 0.5, 0.3], [0.5, 0.5, 0.95], [2.5, 0.5, 0.95], [2.5, 0.5, 0.3]])
    plain = min_snap(path, speed=1.0)  # swings 2.7 m above the 1 m ceiling
    plain_check = verify_trajectory(w, plain, 0.0)
    assert not plain_check.ok and plain_check.outside_bounds > 0
    s = safe_min_snap(w, path, 0.0)
    t = np.linspace(0.0, s.trajectory.duration, 5000)
    assert s.inserted >= 1 and s.margin_check.outside_bounds == 0
    assert np.all(w.contains(s.trajectory.evaluate(t)))
