"""Dynamics: hover, free fall, pure yaw, torque-free rotation, saturation, the RotorPy cross-check."""

from __future__ import annotations

import numpy as np
import pytest
from quadlab.control import (
    CRAZYFLIE,
    GRAVITY,
    ControlError,
    Quadrotor,
    State,
    VehicleParams,
    load_vehicle,
)

NO_DRAG = CRAZYFLIE.with_changes(drag=False)


def test_crazyflie_figures():
    assert CRAZYFLIE.mass == 0.030 and CRAZYFLIE.inertia == (1.43e-5, 1.43e-5, 2.89e-5)
    assert CRAZYFLIE.max_acceleration == pytest.approx(4 * 2.3e-8 * 2500**2 / 0.030)
    assert CRAZYFLIE.max_acceleration == pytest.approx(19.17, abs=0.01)
    np.testing.assert_allclose(np.linalg.norm(CRAZYFLIE.rotor_positions, axis=1), 0.043)


def test_hover_holds_for_10_seconds():
    q = Quadrotor(CRAZYFLIE)
    w = CRAZYFLIE.hover_rotor_speed
    assert 4 * CRAZYFLIE.k_thrust * w**2 == pytest.approx(CRAZYFLIE.mass * GRAVITY, rel=1e-12)
    s = State.hover([0.0, 0.0, 1.0], w)
    for _ in range(5000):
        s = q.step(s, np.full(4, w), 0.002)
    np.testing.assert_allclose(s.x, [0, 0, 1], atol=1e-9)
    np.testing.assert_allclose(s.v, 0, atol=1e-9)
    np.testing.assert_allclose(s.w, 0, atol=1e-9)


def test_free_fall_matches_g():
    q = Quadrotor(NO_DRAG)
    s = State.hover([0.0, 0.0, 10.0], 0.0)
    for _ in range(500):
        s = q.step(s, np.zeros(4), 0.002)
    assert s.v[2] == pytest.approx(-GRAVITY * 1.0, rel=1e-9)
    assert s.x[2] == pytest.approx(10.0 - 0.5 * GRAVITY, rel=1e-9)


def test_pure_yaw_moment_spins_only_yaw():
    q = Quadrotor(NO_DRAG)
    w = CRAZYFLIE.hover_rotor_speed
    cmd = np.array([w + 50, w - 50, w + 50, w - 50])  # same thrust pairs, net yaw moment
    s = State.hover([0.0, 0.0, 1.0], w)
    for _ in range(250):
        s = q.step(s, cmd, 0.002)
    assert abs(s.w[2]) > 0.5
    np.testing.assert_allclose(s.w[:2], 0.0, atol=1e-9)
    np.testing.assert_allclose(s.q[:2], 0.0, atol=1e-9)
    np.testing.assert_allclose(s.x[:2], 0.0, atol=1e-9)


def test_rotors_off_conserve_energy_and_angular_momentum():
    q = Quadrotor(NO_DRAG)
    s = State(
        np.zeros(3),
        np.array([1.0, 0.0, 0.0]),
        np.array([0.1, 0.2, 0.3, 0.927]) / np.linalg.norm([0.1, 0.2, 0.3, 0.927]),
        np.array([3.0, -2.0, 5.0]),
        np.zeros(4),
    )
    inertia = np.diag(CRAZYFLIE.inertia)
    from scipy.spatial.transform import Rotation

    def invariants(st):
        r = Rotation.from_quat(st.q).as_matrix()
        e = (
            0.5 * st.w @ inertia @ st.w
            + 0.5 * CRAZYFLIE.mass * st.v @ st.v
            + CRAZYFLIE.mass * GRAVITY * st.x[2]
        )
        return e, r @ inertia @ st.w

    e0, h0 = invariants(s)
    for _ in range(1000):
        s = q.step(s, np.zeros(4), 0.001)
    e1, h1 = invariants(s)
    assert e1 == pytest.approx(e0, rel=1e-7)
    np.testing.assert_allclose(h1, h0, rtol=1e-7, atol=1e-12)
    assert np.linalg.norm(s.q) == pytest.approx(1.0, abs=1e-12)


def test_saturation_and_no_negative_thrust():
    q = Quadrotor(NO_DRAG)
    s = State.hover([0.0, 0.0, 1.0], 1000.0)
    up = q.step(s, np.full(4, 1e6), 0.01)
    assert np.all(up.rotor_speeds <= CRAZYFLIE.rotor_speed_max)
    down = q.step(s, np.full(4, -1e6), 0.01)
    assert np.all(down.rotor_speeds >= 0.0)
    d = q.derivative(State.hover([0, 0, 1.0], 0.0), np.full(4, -3000.0))
    assert d[5] == pytest.approx(-GRAVITY)  # a negative command gives no downward thrust


def test_bad_vehicle_and_step_input(tmp_path):
    with pytest.raises(ControlError, match="mass"):
        VehicleParams(mass=0.0)
    with pytest.raises(ControlError, match="inertia"):
        VehicleParams(inertia=(1e-5, -1.0, 1e-5))
    f = tmp_path / "heavy.json"
    f.write_text('{"mass": 0.05, "inertia": [2e-5, 2e-5, 4e-5]}')
    v = load_vehicle(f)
    assert v.mass == 0.05 and v.name == "heavy"
    f.write_text('{"mas": 0.05}')
    with pytest.raises(ControlError, match="unknown vehicle fields"):
        load_vehicle(f)
    q = Quadrotor()
    with pytest.raises(ControlError, match="step size"):
        q.step(State.hover([0, 0, 1.0], 1000.0), np.zeros(4), 0.5)
    with pytest.raises(ControlError, match="finite"):
        q.step(State.hover([0, 0, 1.0], 1000.0), np.array([np.nan, 0, 0, 0]), 0.01)
    with pytest.raises(ControlError, match=r"state\.x"):
        State(
            np.array([np.nan, 0, 0]),
            np.zeros(3),
            np.array([0, 0, 0, 1.0]),
            np.zeros(3),
            np.zeros(4),
        ).check()


@pytest.mark.parametrize("drag", [False, True])
def test_matches_rotorpy_multirotor(drag):
    from quadlab.control.rotorpy_adapter import rotorpy_params, state_to_dict
    from rotorpy.vehicles.multirotor import Multirotor

    v = CRAZYFLIE.with_changes(drag=drag)
    theirs = Multirotor(rotorpy_params(v), control_abstraction="cmd_motor_speeds", aero=drag)
    ours = Quadrotor(v)
    qn = np.array([0.05, -0.02, 0.1, 1.0])
    s = State(
        np.array([0.0, 0.0, 1.0]),
        np.array([0.5, -0.3, 0.2]),
        qn / np.linalg.norm(qn),
        np.array([0.3, -0.2, 0.5]),
        np.full(4, 1700.0),
    )
    d = state_to_dict(s)
    for k in range(300):  # 3 s of varying motor commands
        cmd = np.array([1750.0, 1720.0, 1760.0, 1740.0]) + 50 * np.sin(0.05 * k + np.arange(4))
        for _ in range(5):
            s = ours.step(s, cmd, 0.002)
        d = theirs.step(d, {"cmd_motor_speeds": cmd}, 0.01)
    # RotorPy integrates with solve_ivp's default tolerances; agreement is to that level
    np.testing.assert_allclose(s.x, d["x"], atol=2e-4)
    np.testing.assert_allclose(s.v, d["v"], atol=2e-4)
    np.testing.assert_allclose(s.q, d["q"], atol=2e-4)
    np.testing.assert_allclose(s.w, d["w"], atol=2e-3)
    np.testing.assert_allclose(s.rotor_speeds, d["rotor_speeds"], atol=0.1)
