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
    firmware_duty,
    firmware_voltage,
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
@given(v=st.floats(1.0, 4.4))
def test_the_inverse_is_the_firmwares_cubic_inverted(v):
    """Cardano's formula, as the firmware computes it, inverts the cubic (it rises for every
    v, so the inverse is unique): to 1e-9 V."""
    f = P.polyval(v, FIRMWARE_CUBIC)
    if f >= THRUST_MIN:
        assert float(firmware_voltage(np.array(f))) == pytest.approx(v, abs=1e-9)


@settings(max_examples=60, deadline=None)
@given(
    c=st.lists(st.floats(THRUST_MIN, THRUST_MAX), min_size=4, max_size=4), vbat=st.floats(3.1, 4.2)
)
def test_a_drone_the_firmware_knows_gets_its_command(c, vbat):
    """On a battery above 3.08 V the firmware's own drone makes exactly the thrust each
    motor is commanded, up to THRUST_MAX (to 1e-9 N)."""
    np.testing.assert_allclose(compensated_thrust(np.array(c), vbat), c, atol=1e-9)


def test_the_battery_caps_the_voltage_and_an_uncapped_command_reaches_full_duty():
    assert V_AT_THRUST_MAX == pytest.approx(3.0799, abs=1e-3)
    assert compensated_ceiling(4.2) == pytest.approx(THRUST_MAX, abs=1e-9)
    assert compensated_ceiling(3.0) == pytest.approx(P.polyval(3.0, FIRMWARE_CUBIC), rel=1e-12)
    full = compensated_ceiling(3.7, collective_capped=False)
    assert full == pytest.approx(P.polyval(3.7, FIRMWARE_CUBIC), rel=1e-12)  # 0.193 N
    np.testing.assert_allclose(motor_voltage(np.full(4, THRUST_MAX), 2.9), 2.9)
    np.testing.assert_allclose(compensated_thrust(np.full(4, 0.3), 3.7), full, rtol=1e-12)
    assert compensated_thrust(np.array([THRUST_MIN * 0.9, 0.05, 0.05, 0.05]), 4.0)[0] == 0.0
    # one motor past full duty lowers every motor's duty by its excess (attitude first)
    c = np.array([0.25, 0.08, 0.08, 0.08])
    d = firmware_duty(c, 3.7)
    assert d.max() == pytest.approx(1.0, abs=1e-12)
    excess = firmware_voltage(0.25) / 3.7 - 1.0
    np.testing.assert_allclose(d[1:], firmware_voltage(0.08) / 3.7 - excess, rtol=1e-12)


def test_a_dead_battery_stops_the_motors_and_shapes_are_checked():
    """Below 2 V the compensation gives zero duty (the firmware's guard against a damaged
    battery); values that are not sets of four are refused, naming the shape."""
    np.testing.assert_array_equal(compensated_thrust(np.full((3, 4), 0.05), 1.9), 0.0)
    assert compensated_thrust(np.full((2, 5, 4), 0.05), 3.7).shape == (2, 5, 4)
    with pytest.raises(ControlError, match=r"shape \(\.\.\., 4\), got \(3,\)"):
        firmware_duty(np.zeros(3), 3.7)


def test_the_cap_is_the_firmwares_own(firmware):
    """``cap_duty`` against the firmware's ``powerDistributionCap`` (bindings) on the same
    compensated duty, 300 random sets of four (-20000..140000 counts, one past full duty
    in most): to one count (the firmware works in integers)."""
    from quadlab.control.battery_compensation import cap_duty

    u, pwm = firmware.motors_thrust_uncapped_t(), firmware.motors_thrust_pwm_t()
    rng = np.random.default_rng(5)
    for counts in rng.integers(-20000, 140000, size=(300, 4)):
        um, pm = u.motors, pwm.motors
        um.m1, um.m2, um.m3, um.m4 = (int(n) for n in counts)
        firmware.powerDistributionCap(u, pwm)
        ours = cap_duty(counts / 65535.0) * 65535.0
        np.testing.assert_allclose([pm.m1, pm.m2, pm.m3, pm.m4], ours, atol=1.0)


def test_the_default_vehicle_keeps_its_thrust_and_its_ceilings():
    """No cubic, a nominal battery: a firmware loop's motors make the command (as before);
    its collective ceiling is 0.48 N under a capped command (PID, offboard) and the rotor
    model's 0.575 N under onboard Mellinger or Lee (full duty would be 0.77 N)."""
    c = np.array([0.05, 0.07, 0.09, 0.11])
    np.testing.assert_array_equal(CRAZYFLIE.firmware_thrust(c), c)
    assert CRAZYFLIE.firmware_max_thrust == pytest.approx(0.48, abs=1e-9)
    assert firmware_max_thrust_accel(CRAZYFLIE) == pytest.approx(16.0, abs=1e-6)
    assert CRAZYFLIE.firmware_ceiling(False) == pytest.approx(CRAZYFLIE.max_thrust)
    low = CRAZYFLIE.with_changes(battery=3.0)
    assert low.firmware_max_thrust == pytest.approx(4 * P.polyval(3.0, FIRMWARE_CUBIC), rel=1e-9)
    assert low.firmware_thrust(np.full(4, THRUST_MAX)) == pytest.approx(
        P.polyval(3.0, FIRMWARE_CUBIC), rel=1e-9
    )


def test_a_calibrated_drone_through_the_compensation():
    """Its thrust of a command is its own curve at the voltage the firmware chose; a full
    command gives its curve at 3.08 V whatever the battery above that, full duty its curve
    at the battery's voltage (its rotors' full thrust)."""
    for vb in (3.3, 3.9):
        veh = WEAK.params(vb)
        c = np.array([0.03, 0.06, 0.09, 0.12])
        v = motor_voltage(c, vb)
        np.testing.assert_allclose(veh.firmware_thrust(c), WEAK.thrust(v), rtol=1e-12)
        assert veh.firmware_max_thrust == pytest.approx(4 * WEAK.thrust(V_AT_THRUST_MAX))
        assert veh.firmware_ceiling(False) == pytest.approx(4 * WEAK.thrust(vb), rel=1e-9)
        assert veh.max_thrust == pytest.approx(4 * WEAK.thrust(vb), rel=1e-9)
        assert veh.mass == 0.027 and veh.battery == vb
    # 0.28 N: 1.07 g for 27 g, the ceiling the logged PID flights hover at 85-94 % of
    assert WEAK.params(3.9).firmware_max_thrust == pytest.approx(0.2826, abs=2e-3)


def test_a_weak_drone_is_refused_with_the_reason():
    """80 % of a 1.07 g ceiling cannot hold the weight: no trajectory keeps the thrust rule
    in a loop whose command is capped (offboard, onboard PID), a NotFlightReadyError (exit 1)
    naming the ceiling and the loop; onboard Mellinger, whose thrust is not capped, gets the
    motors' full duty, as the direct loop gets the rotors' full thrust on a full battery."""
    from quadlab.experiments.flight_ready import NotFlightReadyError
    from quadlab.experiments.pipeline import loop_limits

    weak = WEAK.params(3.9)
    with pytest.raises(NotFlightReadyError, match=r"1\.07 g\) at a full firmware command"):
        loop_limits(("report", "onboard:mellinger", "offboard:report"), vehicle=weak)
    with pytest.raises(NotFlightReadyError, match=r"onboard:pid"):
        loop_limits(("onboard:pid",), vehicle=weak)
    with pytest.raises(NotFlightReadyError, match="rotors' full thrust"):
        loop_limits(("report",), vehicle=WEAK.params(3.04))
    full = 4 * WEAK.thrust(3.9) / 0.027
    for setups in (("report",), ("report", "onboard:mellinger")):
        lim = loop_limits(setups, vehicle=weak)
        assert lim.max_thrust_accel == pytest.approx(full, rel=1e-9)
    assert loop_limits(("onboard:mellinger", "offboard:report")).max_thrust_accel == (
        pytest.approx(16.0, abs=1e-6)
    )


@pytest.mark.parametrize(
    ("change", "words"),
    [
        ({"battery": 1.5}, "battery must be a voltage"),
        ({"motor_cubic": (0.1, 0.2)}, "motor_cubic must be 4 finite numbers"),
        ({"motor_cubic": (-1.0, 0.0, 0.0, 0.0)}, "gives no thrust at full command"),
        ({"mellinger_mass_thrust": -5.0}, "mellinger_mass_thrust must be a positive number"),
        ({"rotor_height": 0.05}, r"rotor_height must be a height in \[-arm, arm\]"),
        ({"rotor_height": float("nan")}, "rotor_height must be"),
        ({"calibrated_speed": -1.0}, "calibrated_speed must be a positive speed"),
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
    drone the firmware believes, hovers on its setpoint, and so does the weak drone once
    ``ctrlMel.massThrust`` is set for it (``mellinger_hover_mass_thrust``: 220155 counts
    per N against the firmware's 132000). Measured: -0.126 m, +0.000 m and -0.000 m; bounds
    0.08-0.16 m low and within 2 cm."""
    from quadlab.control.firmware import mellinger_hover_mass_thrust
    from quadlab.control.flight_setup import FlightSetup
    from quadlab.control.loops import fly
    from quadlab.trajopt import PiecewisePolynomial

    hover = PiecewisePolynomial(np.array([0.0, 3.0]), np.array([[[0.0, 0.0, 1.0, 0.0]]]))
    weak = WEAK.params(3.9)
    tuned = weak.with_changes(mellinger_mass_thrust=mellinger_hover_mass_thrust(weak))
    assert tuned.mellinger_mass_thrust == pytest.approx(220155, rel=1e-3)
    assert mellinger_hover_mass_thrust(CRAZYFLIE) == pytest.approx(65535 / 0.48, rel=1e-9)
    offsets = {}
    for name, veh in (("calibrated", weak), ("default", CRAZYFLIE), ("tuned", tuned)):
        log = fly(hover, None, FlightSetup("onboard", "mellinger"), vehicle=veh, settle_time=4.0)
        late = log.t[1:] > 4.0
        thrust = (veh.k_thrust * log.commands[late] ** 2).sum(axis=1)
        assert thrust.mean() == pytest.approx(veh.mass * 9.81, rel=0.02)
        offsets[name] = float(np.mean(log.states[1:][late, 2]) - 1.0)
    assert -0.16 <= offsets["calibrated"] <= -0.08, offsets
    assert abs(offsets["default"]) <= 0.02 and abs(offsets["tuned"]) <= 0.02, offsets
