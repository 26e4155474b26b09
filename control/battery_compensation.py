"""The Crazyflie firmware's battery compensation (``motors.c``,
``motorsCompensateBatteryVoltage``, enabled by CONFIG_ENABLE_THRUST_BAT_COMPENSATED), in
numpy: what thrust a drone makes of the firmware's thrust commands on a given battery.

The power distribution's output is a thrust per motor in N (0..THRUST_MAX). The firmware
turns it into the motor voltage its own cubic (FIRMWARE_CUBIC, the 2.1+ propellers'
``VMOTOR2THRUST0..3`` of ``platform_defaults_cf2.h``) says gives that thrust, and that
into the duty cycle voltage / vbat (at most full duty). A command below THRUST_MIN gives
zero duty. The drone then makes the thrust its *own* curve gives at that voltage: the
firmware's, if it knows its drone, or a calibrated one (``control.calibration``).

So the most a compensated drone can make is its curve at min(V_AT_THRUST_MAX, vbat):
above V_AT_THRUST_MAX (3.08 V) the battery does not matter, below it the battery caps the
voltage.
"""

from __future__ import annotations

import numpy as np

FIRMWARE_CUBIC = (-0.02476537916, 0.06523793528, -0.02679250497, 0.00677678930)
"""N per motor in v (V): the firmware's own thrust model for the 2.1+ propellers
(``platform_defaults_cf2.h``, VMOTOR2THRUST0..3), which its battery compensation inverts."""
THRUST_MIN = 0.012817578393224994
"""N per motor: below this the compensation gives zero duty (``THRUST_MIN``)."""
THRUST_MAX = 0.12
"""N per motor: the power distribution's full command (``THRUST_MAX``, 65535)."""
FULL_BATTERY = 4.2
"""V: a charged LiPo cell."""
NOMINAL_BATTERY = 3.7
"""V: a LiPo cell at mid-charge (the firmware's comment in ``motors.c``), the battery quadlab
assumes unless told (``--battery``)."""
EMPTY_BATTERY = 3.0
"""V: a discharged LiPo cell."""
_V = np.linspace(0.0, 5.0, 5001)
_F = np.polynomial.polynomial.polyval(_V, FIRMWARE_CUBIC)
V_AT_THRUST_MAX = float(np.interp(THRUST_MAX, _F, _V))
"""V: the motor voltage the firmware's cubic gives THRUST_MAX at (3.08 V)."""


def motor_voltage(command: np.ndarray, vbat: float) -> np.ndarray:
    """V the compensation drives each motor at for ``command`` (N per motor, any shape) on a
    battery at ``vbat`` V: the firmware cubic's inverse, at most vbat; 0 below THRUST_MIN."""
    c = np.minimum(np.asarray(command, dtype=float), THRUST_MAX)
    v = np.minimum(np.interp(c, _F, _V), vbat)
    return np.where(c < THRUST_MIN, 0.0, v)


def compensated_thrust(
    command: np.ndarray, vbat: float, cubic: tuple[float, ...] = FIRMWARE_CUBIC
) -> np.ndarray:
    """N per motor a drone whose thrust is ``cubic`` (c0..c3, N in motor volts) makes of the
    firmware's ``command`` (N per motor, any shape) on a battery at ``vbat`` V."""
    v = motor_voltage(command, vbat)
    f = np.polynomial.polynomial.polyval(v, cubic)
    return np.where(v > 0.0, np.maximum(f, 0.0), 0.0)


def compensated_ceiling(vbat: float, cubic: tuple[float, ...] = FIRMWARE_CUBIC) -> float:
    """N per motor: the most a drone of ``cubic`` makes through the compensation at ``vbat``
    V (its curve at min(V_AT_THRUST_MAX, vbat))."""
    return float(np.polynomial.polynomial.polyval(min(V_AT_THRUST_MAX, vbat), cubic))
