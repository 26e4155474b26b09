"""The simulator: statuses, collisions between steps, disturbances, batch, step responses."""

from __future__ import annotations

import numpy as np
import pytest
from quadlab.control import ControlError, Disturbances, SE3Controller, simulate
from quadlab.control.step_response import StepReference, step_metrics, step_response
from quadlab.maps import load_world, world_from_dict
from quadlab.planners import plan
from quadlab.trajopt import constant_velocity, min_snap


def test_lab_leg_flies_and_reports(shared_map):
    w = load_world("lab_maze_1")
    tr = min_snap(plan(w, shortcut=True).path, speed=1.0)
    log = simulate(tr, w)
    s = log.summary()
    assert s["success"] and s["status"] == "completed"
    assert s["min_clearance"] >= 0.25
    # the flight counts from when it stays within 0.1 m of the goal: just after the
    # reference itself enters that ball (3.08 s of 3.66 s), behind it by the controller's
    # lag (measured 0.07 s); a flight time off the reference's by more than 0.2 s is a defect
    t = np.linspace(0.0, tr.duration, 20001)
    far = np.linalg.norm(tr.evaluate(t) - tr.evaluate(tr.duration), axis=1) > 0.1
    t_ref = t[np.nonzero(far)[0][-1] + 1]
    assert t_ref - 0.02 <= s["flight_time"] <= t_ref + 0.2
    assert s["max_tracking_error"] < 0.1
    np.testing.assert_allclose(log.positions[-1], w.goal, atol=0.1)
    assert log.states.shape == (len(log.t), 17) and log.commands.shape == (len(log.t) - 1, 4)


def test_collision_between_steps_is_caught():
    # fly straight through a 2 cm wall at 4 m/s: no sample lands in it
    wall = world_from_dict(
        {
            "bounds": {"extents": [0, 6, 0, 2, 0, 2]},
            "blocks": [{"extents": [3.0, 3.02, 0, 2, 0, 2]}],
        }
    )
    tr = min_snap(np.array([[0.5, 1, 1], [5.5, 1, 1]]), speed=3.0)  # peaks near 5.5 m/s
    log = simulate(tr, wall, robot_radius=0.0, control_rate=100.0, physics_rate=100.0)
    assert np.diff(log.positions[:, 0]).max() > 0.04  # steps longer than the wall is thick
    assert log.status == "collided" and log.min_clearance < 0
    assert tr.duration / 3 < log.collision_time < tr.duration * 2 / 3
    assert log.positions[-1][0] < 3.2  # log cut at the contact
    assert np.isnan(log.flight_time) and not log.reached_goal


def test_a_collided_flight_has_no_flight_time():
    # the vehicle tracks its reference closely, so where it hits it is within the goal
    # tolerance of the reference point of that moment: that point is not the goal
    w = world_from_dict(
        {"bounds": {"extents": [0, 4, 0, 2, 0, 2]}, "blocks": [{"extents": [2, 2.5, 0, 2, 0, 2]}]}
    )
    tr = min_snap(np.array([[0.5, 1, 1], [3.5, 1, 1]]), speed=1.0)  # straight into the block
    log = simulate(tr, w)
    assert log.status == "collided" and np.isnan(log.flight_time)
    assert np.isnan(log.summary()["flight_time"]) and not log.summary()["success"]


def test_timed_out_and_diverged():
    far = StepReference(
        np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]), t_step=0.01, duration=0.5
    )
    assert simulate(far, t_final=0.5).status == "timed_out"
    weak = Disturbances(thrust_scale=(1.0, 1.0, 0.0, 1.0))  # a dead motor: it flips
    log = simulate(
        StepReference(np.array([0.0, 0.0, 1.0]), np.zeros(3)), t_final=3.0, disturbances=weak
    )
    assert log.status == "diverged" and log.t[-1] < 3.0


def test_disturbances_are_seeded_and_matter():
    tr = min_snap(np.array([[0, 0, 1], [2, 0, 1], [2, 2, 1.5]], float), speed=1.0)
    d = Disturbances(
        wind=(1.0, 0.0, 0.0),
        gust_std=0.5,
        position_noise=0.005,
        latency=0.01,
        mass_error=0.1,
        seed=3,
    )
    a, b = simulate(tr, disturbances=d), simulate(tr, disturbances=d)
    np.testing.assert_array_equal(a.states, b.states)
    calm = simulate(tr)
    assert np.sqrt(np.mean(a.tracking_error**2)) > 2 * np.sqrt(np.mean(calm.tracking_error**2))
    c = simulate(tr, disturbances=Disturbances(**{**d.__dict__, "seed": 4}))
    assert not np.array_equal(a.states, c.states)


def test_bad_simulation_input():
    tr = constant_velocity(np.array([[0, 0, 1], [1, 0, 1]], float))
    with pytest.raises(ControlError, match="too large"):
        simulate(tr, physics_rate=20.0, control_rate=20.0)
    with pytest.raises(ControlError, match="multiple"):
        simulate(tr, physics_rate=500.0, control_rate=300.0)
    with pytest.raises(ControlError, match="thrust_scale"):
        Disturbances(thrust_scale=(1, 1, 1))
    with pytest.raises(ControlError, match="finite"):

        class Bad:
            duration = 1.0

            def flat_outputs(self, t):
                from quadlab.trajopt import FlatOutputs

                return FlatOutputs(np.full(3, np.nan), *(np.zeros(3),) * 4, 0.0, 0.0)

        simulate(Bad())


def test_step_response_figures():
    """The z step against the linear closed loop of the report's gains. Alone, e'' + Kd e' +
    Kp e = 0 (Kp = 8.95, Kd = 5.41) rises (10-90 %) in 0.97 s, settles (2 %) in 1.58 s and
    overshoots 0.13 %. The vehicle adds a first-order motor lag tau = 72 ms and the rotors'
    induced drag c = 4 w_hover k_z / m = 0.18 1/s, so the linearised loop is
    tau s^3 + (1 + tau c) s^2 + (Kd + c) s + Kp: 0.922 s, 1.756 s, no overshoot. The
    simulated step (nonlinear, RK4) must match that within 2 %."""
    from quadlab.control import CRAZYFLIE, report_gains
    from scipy import signal

    g, v = report_gains(), CRAZYFLIE
    kp, kd = g.kp[2], g.kd[2]
    tau, c = v.motor_time_constant, 4 * v.hover_rotor_speed * v.rotor_drag[2] / v.mass
    t = np.linspace(0.0, 6.0, 60001)
    plain = step_metrics(t, signal.step(signal.lti([kp], [1, kd, kp]), T=t)[1], 1.0, 0.0)
    assert plain.rise_time == pytest.approx(0.97, abs=0.01)
    assert plain.settling_time == pytest.approx(1.58, abs=0.01)
    assert plain.overshoot == pytest.approx(0.0013, abs=1e-4)
    den = [tau, 1 + tau * c, kd + c, kp]
    model = step_metrics(t, signal.step(signal.lti([kp], den), T=t)[1], 1.0, 0.0)
    mz, _ = step_response("z", 0.5)
    assert mz.rise_time == pytest.approx(model.rise_time, rel=0.02)
    assert mz.settling_time == pytest.approx(model.settling_time, rel=0.02)
    assert mz.overshoot <= model.overshoot + 1e-3 and mz.steady_state_error < 1e-3
    # x goes through the attitude loop as well: its lag delays the start and steepens the
    # rise (0.65 s 10-90 %, behind the linear response at first, ahead of it by 0.8 s);
    # not modelled here beyond settling within the same few seconds
    mx, _ = step_response("x", 0.5)
    assert mx.overshoot < 0.02 and mx.settling_time < 1.3 * model.settling_time
    t = np.linspace(0, 4, 401)
    y = 1 - np.exp(-3 * t)
    m = step_metrics(t, y, 1.0, 0.0)
    assert m.rise_time == pytest.approx(np.log(9) / 3, abs=0.01)
    assert m.settling_time == pytest.approx(np.log(50) / 3, abs=0.01)


def test_faster_gains_settle_faster():
    slow, _ = step_response("z", 0.5)
    from quadlab.control import report_gains

    fast, _ = step_response(
        "z", 0.5, controller=SE3Controller(gains=report_gains(settling_time=0.8))
    )
    assert fast.settling_time < slow.settling_time


def test_batch_is_ordered_and_identical_across_processes():
    from quadlab.control import simulate_batch

    tr = min_snap(np.array([[0, 0, 1], [1, 0.5, 1], [2, 0, 1.2]], float), speed=1.0)
    jobs = [
        {"trajectory": tr, "disturbances": Disturbances(gust_std=0.3, wind=(0.5, 0, 0), seed=i)}
        for i in range(4)
    ]
    serial = simulate_batch(jobs)
    parallel = simulate_batch(jobs, processes=2)
    for a, b in zip(serial, parallel, strict=True):
        np.testing.assert_array_equal(a.states, b.states)
    assert not np.array_equal(serial[0].states, serial[1].states)
    with pytest.raises(ControlError, match="trajectory"):
        simulate_batch([{"world": None}])


@pytest.mark.parametrize("seed", range(6))
def test_the_flown_clearance_checks_few_segments_exactly_and_misses_none(seed):
    """``simulator._first_contact`` computes the exact clearance only of segments whose
    Lipschitz bound falls under the least point's clearance (or the contact radius): on a
    random walk that hovers beside a 2 cm wall and may cross it, its least clearance and
    first contact are those of every segment checked exactly (maps.segments_clearance), to
    1e-12 m, at contact radii 0 and 0.1 m; at radius 0 (the certificate's) it checked at most
    a tenth of the segments exactly."""
    from quadlab.control import simulator
    from quadlab.maps.clearance import segments_clearance

    rng = np.random.default_rng(seed)
    world = world_from_dict(
        {
            "bounds": {"extents": [-2, 2, -2, 2, 0, 2]},
            "blocks": [{"extents": [0.3, 0.32, -1, 1, 0, 2]}],
        }
    )
    fast = np.cumsum(rng.normal(0, 0.004, (1500, 3)), axis=0) + np.array([0.1, 0.0, 1.0])
    hover = fast[-1] + rng.normal(0, 2e-4, (3000, 3))  # sub-mm steps, near the wall
    pos = np.vstack([fast, hover])
    every = segments_clearance(pos[:-1], pos[1:], world.obstacles)
    real = simulator.segments_clearance
    for radius in (0.0, 0.1):
        calls = []

        def counted(a, b, boxes, calls=calls):
            calls.append(len(a))
            return real(a, b, boxes)

        simulator.segments_clearance = counted
        try:
            got, first = simulator._first_contact(world, pos, radius)
        finally:
            simulator.segments_clearance = real
        assert got == pytest.approx(every.min(), abs=1e-12)
        hits = np.nonzero(every < radius)[0]
        assert first == (int(hits[0]) if len(hits) else None)
        if radius == 0.0:
            assert sum(calls) <= 0.1 * (len(pos) - 1)
