"""The firmware's battery compensation (``control.battery_compensation``) and a drone that
differs from the one the firmware believes (``VehicleParams.motor_cubic``, ``battery``):
the thrust a firmware loop really gets, its ceiling, and the planning limits taken of it."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from quadlab.control import CRAZYFLIE
from quadlab.control.battery_compensation import (
    FIRMWARE_CUBIC,
    THRUST_MAX,
    THRUST_MIN,
    V_AT_THRUST_MAX,
    compensated_ceiling,
    compensated_thrust,
    motor_voltage,
)
from quadlab.control.calibration import VehicleFile
from quadlab.control.errors import ControlError
from quadlab.control.firmware import firmware_max_thrust_accel

P = np.polynomial.polynomial
WEAK = VehicleFile(mass=0.027, thrust_cubic=(0.02155, 0.02214, -0.00909, 0.00230))
"""The curve quadlab calibrate fits on the 41 usable NanoBench flights (0.339 of the
firmware's plus 30 mN per motor at the stated 27 g), rounded."""


@settings(max_examples=60, deadline=None)
@given(c=st.floats(THRUST_MIN, THRUST_MAX), vbat=st.floats(3.1, 4.2))
def test_a_drone_the_firmware_knows_gets_its_command(c, vbat):
    """The compensation inverts the firmware's own cubic: on a battery above 3.08 V the
    firmware's drone makes exactly the thrust commanded (to the inverse's 1 mV grid:
    |dF/dv| <= 0.1 N/V, so 1e-4 N)."""
    assert float(compensated_thrust(np.array(c), vbat)) == pytest.approx(c, abs=1e-4)


def test_the_battery_caps_the_voltage_below_3_08_v():
    assert V_AT_THRUST_MAX == pytest.approx(3.0799, abs=1e-3)
    assert compensated_ceiling(4.2) == pytest.approx(THRUST_MAX, abs=1e-4)
    assert compensated_ceiling(3.0) == pytest.approx(P.polyval(3.0, FIRMWARE_CUBIC), rel=1e-12)
    assert float(motor_voltage(np.array(THRUST_MAX), 2.9)) == 2.9
    assert float(compensated_thrust(np.array(THRUST_MIN * 0.9), 4.0)) == 0.0  # zero duty


def test_the_default_vehicle_is_unchanged_above_3_08_v():
    """No cubic and a nominal battery: the firmware loops fly as before (command = thrust)."""
    assert not CRAZYFLIE.maps_firmware_thrust
    assert CRAZYFLIE.firmware_max_thrust == pytest.approx(0.48, abs=1e-4)
    assert firmware_max_thrust_accel(CRAZYFLIE) == pytest.approx(16.0, abs=1e-3)
    low = CRAZYFLIE.with_changes(battery=3.0)
    assert low.maps_firmware_thrust
    assert low.firmware_max_thrust == pytest.approx(4 * P.polyval(3.0, FIRMWARE_CUBIC), rel=1e-9)


def test_a_calibrated_drone_through_the_compensation():
    """Its thrust of a command is its own curve at the voltage the firmware chose; its
    firmware ceiling is the curve at 3.08 V whatever the battery above that, and its rotors'
    full thrust is the curve at the battery's voltage."""
    for vb in (3.3, 3.9):
        veh = WEAK.params(vb)
        c = np.array([0.03, 0.06, 0.09, 0.12])
        v = motor_voltage(c, vb)
        np.testing.assert_allclose(veh.firmware_thrust(c), WEAK.thrust(v), rtol=1e-12)
        assert veh.firmware_max_thrust == pytest.approx(4 * WEAK.thrust(V_AT_THRUST_MAX))
        assert veh.max_thrust == pytest.approx(4 * WEAK.thrust(vb), rel=1e-9)
        assert veh.mass == 0.027 and veh.battery == vb
    # 0.28 N: 1.07 g for 27 g, the ceiling the logged flights hover at 85-94 % of
    assert WEAK.params(3.9).firmware_max_thrust == pytest.approx(0.2826, abs=2e-3)


def test_a_weak_drone_is_refused_with_the_reason():
    """80 % of a 1.07 g ceiling cannot hold the weight: no trajectory keeps the thrust rule,
    a NoSolutionError (exit 1) naming the ceiling; the direct loop on a full battery can."""
    from quadlab.experiments.flight_ready import NotFlightReadyError
    from quadlab.experiments.pipeline import loop_limits

    with pytest.raises(NotFlightReadyError, match=r"1\.07 g\) at a full firmware command"):
        loop_limits(("report", "onboard:mellinger"), vehicle=WEAK.params(3.9))
    with pytest.raises(NotFlightReadyError, match="rotors' full thrust"):
        loop_limits(("report",), vehicle=WEAK.params(3.04))
    lim = loop_limits(("report",), vehicle=WEAK.params(3.9))
    assert lim.max_thrust_accel == pytest.approx(4 * WEAK.thrust(3.9) / 0.027, rel=1e-9)


@pytest.mark.parametrize(
    ("change", "words"),
    [
        ({"battery": 1.5}, "battery must be a voltage"),
        ({"motor_cubic": (0.1, 0.2)}, "motor_cubic must be 4 finite numbers"),
        ({"motor_cubic": (-1.0, 0.0, 0.0, 0.0)}, "gives no thrust at full command"),
    ],
)
def test_bad_vehicle_values_are_named(change, words):
    with pytest.raises(ControlError, match=words):
        CRAZYFLIE.with_changes(**change)


def test_a_calibrated_drone_hangs_below_its_setpoint_as_the_real_one_does(firmware):
    """Flown onboard by Mellinger, the weak drone holds its weight (mean rotor thrust within
    2 %) but hangs below the setpoint: the firmware's commands buy it less thrust than it
    believes, and Mellinger's height integral is capped (i_range_z), so the offset stays.
    The real Mellinger flights hang 9-11 cm low (issue 25); quadlab's default vehicle, the
    drone the firmware believes, hovers on its setpoint. Measured: -0.126 m and +0.000 m;
    bounds 0.08-0.16 m low and within 2 cm."""
    from quadlab.control.flight_setup import FlightSetup
    from quadlab.control.loops import fly
    from quadlab.trajopt import PiecewisePolynomial

    hover = PiecewisePolynomial(np.array([0.0, 3.0]), np.array([[[0.0, 0.0, 1.0, 0.0]]]))
    offsets = {}
    for name, veh in (("calibrated", WEAK.params(3.9)), ("default", CRAZYFLIE)):
        log = fly(hover, None, FlightSetup("onboard", "mellinger"), vehicle=veh, settle_time=4.0)
        late = log.t[1:] > 4.0
        thrust = (veh.k_thrust * log.commands[late] ** 2).sum(axis=1)
        assert thrust.mean() == pytest.approx(veh.mass * 9.81, rel=0.02)
        offsets[name] = float(np.mean(log.states[1:][late, 2]) - 1.0)
    assert -0.16 <= offsets["calibrated"] <= -0.08, offsets
    assert abs(offsets["default"]) <= 0.02, offsets
