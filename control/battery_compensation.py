"""The Crazyflie firmware's motor stage in Python: what thrust a drone makes of the power
distribution's commands on a given battery (firmware 2a18fc2 / 2025.12.1,
``stabilizer.c`` ``controlMotors``: ``powerDistribution``, ``batteryCompensation``, then
``powerDistributionCap``).

1. The power distribution's output is a thrust per motor, in counts of THRUST_MAX / 65535
   (here in N). It is *not* capped: a controller whose collective thrust is unbounded
   (Mellinger, Lee) may ask more than THRUST_MAX of a motor.
2. The battery compensation (``motors.c``, ``motorsCompensateBatteryVoltage``, enabled by
   CONFIG_ENABLE_THRUST_BAT_COMPENSATED) turns each into the motor voltage its own cubic
   (FIRMWARE_CUBIC, the 2.1+ propellers' ``VMOTOR2THRUST0..3`` of
   ``platform_defaults_cf2.h``) says gives that thrust (Cardano's formula, as the firmware
   does; zero below THRUST_MIN), and that into the duty cycle voltage / vbat, still
   uncapped.
3. The cap (``powerDistributionCap``): when a motor's duty is above full, every motor's duty
   is lowered by that excess (attitude before thrust); none goes below zero (idle thrust is
   0 without arming).

The drone then makes the thrust its *own* curve gives at vbat x duty: the firmware's, if
it knows its drone, or a calibrated one (``control.calibration``).

So the most one motor can make is its curve at the battery's voltage (full duty). A full
*collective* command (65535 per motor, what PID's position loop and an attitude setpoint
are capped at) gives the curve at min(V_AT_THRUST_MAX, vbat): above V_AT_THRUST_MAX
(3.08 V) the battery does not matter for those. The logged NanoBench flights confirm both:
their PID's logged ``cmd_thrust`` through steps 2-3 gives the logged mean duty within 3 %
(median over a flight), no PID flight's four motors average more than 3.11 V, and their
Mellinger's average 3.04-3.40 V on take-off (median 3.24 V) (``tests/control/test_flightlogs.py``).
The firmware low-passes its battery reading (``supplyVoltage``, 0.01 per 1 kHz tick);
here ``vbat`` is that filtered voltage.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from quadlab.control.errors import ControlError

FIRMWARE_CUBIC = (-0.02476537916, 0.06523793528, -0.02679250497, 0.00677678930)
"""N per motor in v (V): the firmware's own thrust model for the 2.1+ propellers
(``platform_defaults_cf2.h``, VMOTOR2THRUST0..3), which its battery compensation inverts."""
THRUST_MIN = 0.012817578393224994
"""N per motor: below this the compensation gives zero duty (``THRUST_MIN``)."""
THRUST_MAX = 0.12
"""N per motor: a full (65535) power-distribution command (``THRUST_MAX``)."""
FULL_BATTERY = 4.2
"""V: a charged LiPo cell."""
NOMINAL_BATTERY = 3.7
"""V: a LiPo cell at mid-charge (the firmware's comment in ``motors.c``), the battery quadlab
assumes unless told (``--battery``)."""
EMPTY_BATTERY = 3.0
"""V: a discharged LiPo cell."""
MIN_SUPPLY = 2.0
"""V: below this the compensation stops the motors (a damaged battery)."""


_C0, _C1, _C2, _C3 = FIRMWARE_CUBIC
_P = -_C2 / (3.0 * _C3)
_Q0 = _P**3 + (_C2 * _C1 - 3.0 * _C3 * _C0) / (6.0 * _C3 * _C3)
_Q1 = 3.0 * _C3 / (6.0 * _C3 * _C3)
_K = (_C1 / (3.0 * _C3) - _P * _P) ** 3
"""Cardano's constants for the firmware's cubic: q = _Q0 + _Q1 thrust (``_voltage``)."""


def _cbrt(x: float) -> float:
    """The real cube root (math.cbrt is not one numba compiles)."""
    return math.copysign(abs(x) ** (1.0 / 3.0), x)


def _voltage(thrust: float) -> float:
    """V at which the firmware's cubic gives ``thrust`` (N), 0 below THRUST_MIN: the
    firmware's Cardano formula (p, q, r of ``motorsCompensateBatteryVoltage``)."""
    if thrust < THRUST_MIN:
        return 0.0
    q = _Q0 + _Q1 * thrust
    qrp = math.sqrt(q * q + _K)
    return _cbrt(q + qrp) + _cbrt(q - qrp) + _P


def _cap4(duty, full) -> None:
    """``powerDistributionCap`` on one set of four duties (1 = full), in place: all lowered
    by the highest one's excess over ``full``, none below zero."""
    top = max(max(duty[0], duty[1]), max(duty[2], duty[3]))
    excess = max(top - full, 0.0)
    for i in range(4):
        duty[i] = max(duty[i] - excess, 0.0)


def _duty4(command, vbat, full, out) -> None:
    """The four duties ``out`` (1 = full) of one set of uncapped commands (N) on a battery
    at ``vbat`` V: the compensation, then the cap."""
    for i in range(4):
        out[i] = _voltage(command[i]) / vbat if vbat >= MIN_SUPPLY else 0.0
    _cap4(out, full)


def motor_stage(
    command: Any,
    vbat: float,
    cubic: Any,
    freewheel: float,
    full: float,
    exact_below: float,
    out: Any,
) -> None:
    """The thrust (N) per motor ``out`` (4,) a drone makes of one set of uncapped power-
    distribution commands ``command`` (4,), N per motor, on a battery at ``vbat`` V: the
    compensation and the cap at duty ``full`` (module docstring, steps 2-3), then its own
    curve ``cubic`` (c0..c3, N in motor volts) at the motor voltage its duty d gives,
    vbat d - (1 - d) ``freewheel`` (``motor_volts``; 0 V: the firmware's vbat d). Where the
    drone's curve is the firmware's and every command lies in [THRUST_MIN,
    ``exact_below``] the thrust is the command exactly (the compensation inverts that
    curve; 0: no such shortcut).

    The motor stage's one implementation, with ``_duty4`` and ``_cap4``: plain Python here
    (on lists or arrays) and compiled into the firmware loop (``control._firmware_kernel``)."""
    lo = min(min(command[0], command[1]), min(command[2], command[3]))
    hi = max(max(command[0], command[1]), max(command[2], command[3]))
    if exact_below > 0.0 and lo >= THRUST_MIN and hi <= exact_below:
        for i in range(4):
            out[i] = command[i]
        return
    _duty4(command, vbat, full, out)
    c0, c1, c2, c3 = cubic[0], cubic[1], cubic[2], cubic[3]
    for i in range(4):
        v = vbat * out[i] - (1.0 - out[i]) * freewheel if out[i] > 0.0 else 0.0
        out[i] = max(((c3 * v + c2) * v + c1) * v + c0, 0.0) if v > 0.0 else 0.0


def motor_volts(duty: Any, vbat: Any, freewheel: float = 0.0) -> np.ndarray:
    """V: the voltage a brushed motor runs at on duty ``duty`` (0-1, any shape) of a
    battery at ``vbat`` V (broadcast): vbat d less the freewheel diode's drop ``freewheel``
    (V) over the off part of each PWM period, (1 - d) ``freewheel`` (``calibration.thrust``
    fits it; 0: the firmware's model, vbat d); 0 where the duty is 0."""
    d = np.asarray(duty, dtype=float)
    v = np.asarray(vbat, dtype=float) * d - (1.0 - d) * freewheel
    return np.where(d > 0.0, np.maximum(v, 0.0), 0.0)


def _rows(command: np.ndarray) -> tuple[np.ndarray, list[list[float]]]:
    """(the array, its rows of four as lists) of (..., 4) values."""
    c = np.asarray(command, dtype=float)
    if c.ndim == 0 or c.shape[-1] != 4:
        raise ControlError(f"motor stage: expected values of shape (..., 4), got {c.shape}")
    return c, [c.tolist()] if c.ndim == 1 else c.reshape(-1, 4).tolist()


def firmware_voltage(thrust: np.ndarray) -> np.ndarray:
    """V: the motor voltage at which the firmware's cubic gives ``thrust`` (N per motor, any
    shape), Cardano's formula as ``motorsCompensateBatteryVoltage`` computes it (the cubic
    rises for every v, so the inverse is unique); 0 below THRUST_MIN."""
    t = np.asarray(thrust, dtype=float)
    return np.array([_voltage(x) for x in t.ravel().tolist()]).reshape(t.shape)


V_AT_THRUST_MAX = _voltage(THRUST_MAX)
"""V: the motor voltage the firmware's cubic gives THRUST_MAX at (3.08 V)."""


def firmware_duty(command: np.ndarray, vbat: float, full: float = 1.0) -> np.ndarray:
    """Duty cycles (..., 4) in [0, ``full``] the firmware drives the motors at for the power
    distribution's uncapped ``command`` (..., 4), N per motor, on a battery at ``vbat`` V:
    the compensation, then the cap (module docstring, steps 2-3). ``full`` < 1 models motors
    that reach their full speed before full duty (``VehicleParams.firmware_thrust``)."""
    c, rows = _rows(command)
    out = [[0.0] * 4 for _ in rows]
    for r, d in zip(rows, out, strict=True):
        _duty4(r, vbat, full, d)
    return np.array(out).reshape(c.shape)


def cap_duty(duty: np.ndarray, full: float = 1.0) -> np.ndarray:
    """The firmware's cap (``powerDistributionCap``) of compensated duty cycles (..., 4),
    1 = full duty: when one is above ``full``, all are lowered by its excess; none below
    zero."""
    d, rows = _rows(duty)
    for r in rows:
        _cap4(r, full)
    return np.array(rows).reshape(d.shape)


def motor_voltage(command: np.ndarray, vbat: float, full: float = 1.0) -> np.ndarray:
    """V (..., 4) each motor runs at for the uncapped ``command`` (..., 4), N per motor, on
    a battery at ``vbat`` V: vbat x ``firmware_duty``."""
    return vbat * firmware_duty(command, vbat, full)


def compensated_thrust(
    command: np.ndarray,
    vbat: float,
    cubic: tuple[float, ...] = FIRMWARE_CUBIC,
    full: float = 1.0,
    exact_below: float = 0.0,
    freewheel: float = 0.0,
) -> np.ndarray:
    """N per motor (..., 4) a drone whose thrust is ``cubic`` (c0..c3, N in motor volts)
    makes of the power distribution's uncapped ``command`` (..., 4), N per motor, on a
    battery at ``vbat`` V (``full``: the duty its motors reach full speed at;
    ``exact_below``, ``freewheel`` V: see ``motor_stage``), one ``motor_stage`` per set of
    four."""
    c, rows = _rows(command)
    cub = tuple(float(x) for x in cubic)
    out = []
    for r in rows:
        row = [0.0] * 4
        motor_stage(r, vbat, cub, float(freewheel), full, exact_below, row)
        out.append(row)
    return np.array(out[0] if c.ndim == 1 else out).reshape(c.shape)


def full_speed(rotor_max: float, vbat: float) -> tuple[float, float]:
    """(N per motor, duty) for a drone of the firmware's own curve whose rotors make at most
    ``rotor_max`` N: the most one motor makes through the stage on a battery at ``vbat`` V
    (its rotors' full thrust, or full duty if that is less) and the duty it takes there
    (1 or less): where the cap applies."""
    v = min(_voltage(rotor_max), vbat)
    return ((_C3 * v + _C2) * v + _C1) * v + _C0, v / vbat


def compensated_ceiling(
    vbat: float,
    cubic: tuple[float, ...] = FIRMWARE_CUBIC,
    *,
    collective_capped: bool = True,
    freewheel: float = 0.0,
) -> float:
    """N per motor: the most a drone of ``cubic`` makes on a battery at ``vbat`` V, all four
    motors alike: with ``collective_capped`` (the controller's collective command is at most
    65535 per motor: PID, an attitude setpoint) its curve at the duty min(V_AT_THRUST_MAX,
    vbat) / vbat; otherwise (Mellinger, Lee) at full duty, its curve at vbat. The motor
    voltage is ``motor_volts`` of that duty (``freewheel`` V: its drop; none at full duty)."""
    d = min(V_AT_THRUST_MAX, vbat) / vbat if collective_capped else 1.0
    v = float(motor_volts(d, vbat, freewheel))
    return float(np.polynomial.polynomial.polyval(v, cubic))
