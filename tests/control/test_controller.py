"""The SE(3) controller: report gains, attitude error, hover, allocation priority."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from quadlab.control import CRAZYFLIE, GRAVITY, ControlError, SE3Controller, State, report_gains
from quadlab.control import _kernels as K
from quadlab.trajopt import FlatOutputs
from scipy.spatial.transform import Rotation

Z3 = np.zeros(3)


def hover_flat(p=(0.0, 0.0, 1.0), yaw=0.0):
    return FlatOutputs(np.array(p, float), Z3, Z3, Z3, Z3, yaw, 0.0)


def test_report_gains():
    g = report_gains()
    wn = 2 * np.pi / 1.627
    np.testing.assert_allclose(g.kp, 0.6 * wn**2)
    np.testing.assert_allclose(g.kd, 0.7 * 2 * wn)
    assert g.kp[0] == pytest.approx(8.948, abs=1e-3) and g.kd[0] == pytest.approx(5.407, abs=1e-3)
    with pytest.raises(ControlError, match="settling_time"):
        report_gains(settling_time=0.0)


def test_hover_command_is_the_weight():
    c = SE3Controller().update(
        0.0, State.hover([0, 0, 1.0], CRAZYFLIE.hover_rotor_speed), hover_flat()
    )
    assert c.thrust == pytest.approx(CRAZYFLIE.mass * GRAVITY, rel=1e-12)
    np.testing.assert_allclose(c.moment, 0.0, atol=1e-15)
    np.testing.assert_allclose(c.rotor_speeds, CRAZYFLIE.hover_rotor_speed, rtol=1e-12)


@settings(max_examples=50, deadline=None)
@given(st.floats(-np.pi, np.pi), st.floats(-0.5, 0.5), st.floats(-0.5, 0.5))
def test_attitude_error_is_zero_at_the_desired_attitude_and_restoring(yaw, roll, pitch):
    ctrl = SE3Controller()
    s = State.hover([0, 0, 1.0], 1000.0, yaw=yaw)
    c = ctrl.update(0.0, s, hover_flat(yaw=yaw))
    np.testing.assert_allclose(c.moment, 0.0, atol=1e-12)  # R = R_des: no attitude error
    # a small roll/pitch away from level must be pushed back: moment opposes the tilt
    rot = Rotation.from_euler("z", yaw) * Rotation.from_euler("xy", [roll, pitch])
    tilted = State(np.array([0, 0, 1.0]), Z3, rot.as_quat(), Z3, np.full(4, 1000.0))
    m = ctrl.update(0.0, tilted, hover_flat(yaw=yaw)).moment
    tilt = Rotation.from_euler("xy", [roll, pitch]).as_rotvec()  # the error, in the body frame
    if np.linalg.norm(tilt) > 1e-3:
        assert np.dot(m, tilt) < 0


def test_saturation_keeps_thrust_and_roll_pitch_before_yaw():
    p = CRAZYFLIE.vector()
    u1 = CRAZYFLIE.mass * GRAVITY
    big_yaw = np.array([0.0, 0.0, 1e-2])
    cmd = K.allocate(u1, big_yaw, p)
    thrust = CRAZYFLIE.k_thrust * cmd**2
    assert thrust.sum() == pytest.approx(u1, rel=1e-9)  # collective thrust kept
    roll_and_yaw = np.array([2e-4, 0.0, 1e-2])
    f = CRAZYFLIE.k_thrust * K.allocate(u1, roll_and_yaw, p) ** 2
    a = CRAZYFLIE.allocation_matrix() @ f
    assert a[0] == pytest.approx(u1, rel=1e-9)
    assert a[1] == pytest.approx(2e-4, rel=1e-6)  # roll kept in full
    assert 0 < a[3] < 1e-2  # yaw cut back
    huge = K.allocate(10.0, np.array([1.0, 1.0, 1.0]), p)
    assert np.all((huge >= 0) & (huge <= CRAZYFLIE.rotor_speed_max))


def test_bad_reference_is_refused():
    with pytest.raises(ControlError, match="finite"):
        SE3Controller().update(0.0, State.hover([0, 0, 1.0], 1000.0), hover_flat(p=(np.nan, 0, 1)))
