"""The firmware's own controllers, power distribution and planner through control.firmware:
hover, a gentle line, the motor order, the motor model, the float32 evaluation of quadlab's
pieces, and the NaN Brescianini gives at an exactly vertical thrust."""

from __future__ import annotations

import numpy as np
import pytest
from quadlab.control import CRAZYFLIE, GRAVITY, ControlError, Disturbances
from quadlab.control.firmware import (
    FIRMWARE_CONTROLLERS,
    INSTALL_HINT,
    FirmwareController,
    FirmwareMissing,
    firmware_evaluate,
    firmware_max_thrust_accel,
    motor_thrust,
    sysid_thrust,
)
from quadlab.control.flight_setup import FlightSetup
from quadlab.control.loops import fly
from quadlab.control.state import State
from quadlab.trajopt import PiecewisePolynomial, min_snap
from quadlab.trajopt.trajectory_files import crazyflie_rows

HOLD = np.array([0.3, -0.2, 1.0])


def _hold(seconds: float) -> PiecewisePolynomial:
    c = np.zeros((1, 8, 4))
    c[0, 0, :3] = HOLD
    return PiecewisePolynomial(np.array([0.0, seconds]), c)


def _hover(name: str, seconds: float = 6.0, **kw):
    return fly(_hold(seconds), None, FlightSetup("onboard", name), settle_time=0.0, **kw)


@pytest.mark.parametrize("name", ["mellinger", "lee"])
def test_mellinger_and_lee_hover_within_1_cm(firmware, name):
    log = _hover(name, disturbances=Disturbances(position_noise=0.002, seed=3))
    assert log.status == "completed"
    assert log.tracking_error.max() < 0.01  # from rest at the setpoint, with 2 mm mocap noise


def test_pid_hover_settles_within_1_cm_once_its_integrator_has(firmware):
    """The PID position loop starts 5 cm low (its thrust base is for a lighter vehicle) and
    its integrator lifts it: within 1 cm after 8 s."""
    log = _hover("pid", seconds=12.0)
    err = log.tracking_error
    assert err[log.t < 2.0].max() > 0.02  # it really starts off (the test can fail)
    assert err[log.t > 8.0].max() < 0.01


def test_brescianini_hovers_low_by_its_compiled_mass_and_survives_its_nan(firmware):
    """Brescianini has no mass parameter: it commands CF_MASS = 29 g times the acceleration
    it wants, so on the 30 g vehicle it settles where its position loop supplies the rest,
    g tau_z^2 (m / CF_MASS - 1) below the setpoint (tau_z = 0.3 s; no integrator). At an
    exactly vertical thrust it returns NaN: the previous motor command is kept and counted,
    and the vehicle does not drop."""
    log = _hover("brescianini", seconds=8.0)
    sag = GRAVITY * 0.3**2 * (CRAZYFLIE.mass / 0.029 - 1.0)
    z_err = log.positions[log.t > 5.0, 2] - HOLD[2]
    np.testing.assert_allclose(z_err, -sag, atol=5e-4)
    assert log.info["nan_outputs"] > 0 and log.status == "completed"
    assert log.positions[:, 2].min() > HOLD[2] - 0.04


@pytest.mark.parametrize("name", FIRMWARE_CONTROLLERS)
def test_firmware_controllers_follow_a_gentle_line(firmware, name):
    tr = min_snap(np.array([[0.0, 0.0, 1.0], [1.5, 0.5, 1.2]]), speed=0.5)
    log = fly(tr, None, FlightSetup("onboard", name))
    assert log.status == "completed" and log.reached_goal
    # Mellinger and Lee track the feedforward within centimetres (Lee, lightly damped in
    # attitude with the 72 ms motor lag, 3.5 cm); Brescianini's position
    # loop is slow by design (0.3 s) and PID has no acceleration feedforward
    bound = {"mellinger": 0.03, "lee": 0.05, "brescianini": 0.12, "pid": 0.6}[name]
    assert log.tracking_error.max() < bound
    assert np.linalg.norm(log.positions[-1] - tr.evaluate(tr.duration)) < 0.04


def test_motor_order_a_positive_roll_torque_lifts_the_left_rotors(firmware):
    """Lee in attitude mode asked to roll right (positive roll, +y side up): the power
    distribution's larger commands land on quadlab's rotors 1 and 4 (front left and back
    left, +y), the smaller ones on 2 and 3."""
    fc = FirmwareController("lee", CRAZYFLIE)
    s = State.hover(np.zeros(3), CRAZYFLIE.hover_rotor_speed).pack()
    fc.set_state(s)
    roll = 0.2
    r = np.array([[1, 0, 0], [0, np.cos(roll), -np.sin(roll)], [0, np.sin(roll), np.cos(roll)]])
    fc.set_attitude(0.3, r, np.zeros(3))
    f = fc.step(0)
    assert f[0] > f[1] and f[3] > f[2] and f[0] > f[2] and f[3] > f[1]
    np.testing.assert_allclose(f.sum(), 0.3, rtol=1e-3)  # the collective thrust is kept


def test_motor_model_figures():
    np.testing.assert_allclose(motor_thrust(65535), 0.12)
    np.testing.assert_allclose(motor_thrust(np.array([0, 32767.5])), [0.0, 0.06])
    np.testing.assert_allclose(sysid_thrust(65535), 0.1267, atol=2e-4)  # the README's 0.127 N
    assert sysid_thrust(65535) > motor_thrust(65535)  # the compensated command is reachable
    np.testing.assert_allclose(firmware_max_thrust_accel(CRAZYFLIE), 0.48 / 0.030)


def test_the_firmware_evaluates_quadlabs_pieces_to_float32_precision(firmware):
    """``piecewise_eval`` (float32) against quadlab's float64 polynomial: within 4 units in
    the last place of the largest coordinate, plus 1 um for the local-time rounding."""
    pts = np.array([[0.0, 0.0, 1.0], [1.2, 0.8, 1.5], [2.5, -0.4, 1.1], [3.0, 1.5, 1.6]])
    tr = min_snap(pts, speed=1.2)
    rows = crazyflie_rows(tr)
    t = np.linspace(0.0, tr.duration + 0.5, 4001)
    got = firmware_evaluate(rows, t)
    want = tr.evaluate(t)
    bound = 4 * np.finfo(np.float32).eps * np.abs(want).max() + 1e-6
    assert np.abs(got - want).max() <= bound
    assert np.abs(got - want).max() > 0  # float32, not a copy of the float64 values


def test_firmware_controller_names_and_missing_bindings(no_firmware):
    with pytest.raises(ControlError, match="unknown firmware controller 'bogus'"):
        FirmwareController("bogus", CRAZYFLIE)
    with pytest.raises(FirmwareMissing, match="pip install") as exc:
        FirmwareController("lee", CRAZYFLIE)
    assert INSTALL_HINT in str(exc.value)
