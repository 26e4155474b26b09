"""A flight's motor trim: how much thrust each motor made per duty that day, relative to
the others, read off the end of its take-off (``motor_trim``).

A Crazyflie in level flight needs the same thrust of every motor, so a motor that needs
more duty than the others makes less per duty: a worn or chipped propeller, a motor
running hot. A battery off the centre of mass looks the same in level flight, and
``balance_offset`` gives that reading: the motors equal, the centre of mass where the four
thrusts balance (what a replay flies by default, ``control.replay``; the two part at full
duty, where a trim takes the weak motor's whole share off the ceiling). The
NanoBench drone's trim changes between its sessions: its weakest motor (M4 on 25 of the 35
flights, M1 on 9) makes 0.86-0.99 of the four's mean, M4 0.86-1.06 and M1 0.91-1.17
(through the split's training curve), and within a flight the airborne phase's trim stays
within a median 2.1 % of its take-off's. Level, the four reach their ceiling when the
weakest reaches full duty: at 0.86 it is 14 % below four motors at the curve's full duty.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from quadlab.control.battery_compensation import FIRMWARE_CUBIC
from quadlab.control.errors import FlightLogError
from quadlab.control.flightlogs.record import FlightRecord

TRIM_WINDOW = 0.3
"""s: the end of the take-off phase that ``motor_trim`` reads the trim from."""

Thrust = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""(duty (N, 4) in counts of 65535, vbat (N, 1) V) -> (N, 4) N per motor: a drone's curve."""


def firmware_thrust(duty: np.ndarray, vbat: np.ndarray) -> np.ndarray:
    """(N, 4) N: the firmware's own curve (``FIRMWARE_CUBIC``) at vbat x duty / 65535."""
    return np.polynomial.polynomial.polyval(vbat * duty / 65535.0, FIRMWARE_CUBIC)


def _takeoff_end(rec: FlightRecord, window: float) -> tuple[np.ndarray, np.ndarray] | None:
    """(duty (M, 4) counts, vbat (M,) V) over the last ``window`` s of the take-off phase,
    the samples with all four motors running; None where there are none."""
    if not (isinstance(window, (int, float)) and window > 0.0):
        raise FlightLogError(f"motor trim window {window!r}: expected seconds > 0")
    take = rec.phase("takeoff")
    if take is None or rec.duty is None or rec.vbat is None:
        return None
    w = (rec.t > take.end - window) & (rec.t <= take.end)
    duty = np.asarray(rec.duty[w], dtype=float)
    vb = np.asarray(rec.vbat[w], dtype=float)
    ok = np.all(np.isfinite(duty) & (duty > 0.0), axis=1) & np.isfinite(vb)
    return (duty[ok], vb[ok]) if np.any(ok) else None


def _takeoff_thrust(rec: FlightRecord, thrust: Thrust | None, window: float) -> np.ndarray | None:
    """(4,) N: each motor's mean thrust over the last ``window`` s of the take-off phase
    through ``thrust`` (default ``firmware_thrust``), M1..M4; None where ``_takeoff_end``
    finds no samples or a motor makes none."""
    got = _takeoff_end(rec, window)
    if got is None:
        return None
    duty, vb = got
    mean = np.mean((thrust or firmware_thrust)(duty, vb[:, None]), axis=0)
    return mean if np.all(mean > 0.0) else None


def duty_balance(rec: FlightRecord, window: float = TRIM_WINDOW) -> np.ndarray | None:
    """(4,) each motor's mean duty over the last ``window`` s of the take-off phase against
    the four's mean, in the log's motor order (M1..M4): the trim as the log shows it,
    without a curve (``quadlab log``). None where ``motor_trim`` would be.

    Raises:
        FlightLogError: ``window`` is not a positive number of seconds.
    """
    got = _takeoff_end(rec, window)
    if got is None:
        return None
    m = got[0].mean(axis=0)
    return m / m.mean()


def motor_trim(
    rec: FlightRecord, thrust: Thrust | None = None, window: float = TRIM_WINDOW
) -> np.ndarray | None:
    """(4,) the flight's motor trim in the log's motor order (M1..M4): each motor's mean
    thrust over the last ``window`` s of the take-off phase, through the drone's curve,
    divided into the four's mean (mean / its own), so 1 is as the curve says and the four
    give the curve's total where they were measured. None where the log has no take-off
    phase, no duty or no battery, or no sample there with all four motors running.

    Args:
        rec: the flight.
        thrust: the drone's curve (a ``calibration.VehicleFile``'s: its ``thrust`` of its
            ``motor_volts``); None: the firmware's own (``firmware_thrust``), the drone a
            replay without a vehicle file flies.
        window: s (> 0) of the take-off phase's end to average over.

    Raises:
        FlightLogError: ``window`` is not a positive number of seconds.
    """
    mean = _takeoff_thrust(rec, thrust, window)
    return None if mean is None else mean.mean() / mean


def balance_offset(
    rec: FlightRecord,
    positions: np.ndarray,
    thrust: Thrust | None = None,
    window: float = TRIM_WINDOW,
) -> np.ndarray | None:
    """(2,) m: the take-off's duty imbalance read as the centre of mass off the rotors'
    centre rather than as a motor trim (``motor_trim``): the point the four motors'
    thrusts over the last ``window`` s of the take-off phase (through the drone's curve,
    the motors equal) balance about, sum_i r_i F_i / sum_i F_i with ``positions`` (4, 2) m
    the rotor hubs' body x, y in the log's motor order (M1..M4). Level, the two readings
    fly the same; at full duty a trim takes the weak motor's share off the ceiling, an
    offset only what its torque needs. On the shared flights it is 0.2-2 mm. None where
    ``motor_trim`` would be.

    Raises:
        FlightLogError: ``window`` is not a positive number of seconds, or ``positions`` is
            not (4, 2).
    """
    r = np.asarray(positions, dtype=float)
    if r.shape != (4, 2):
        raise FlightLogError(f"rotor positions of shape {r.shape}: expected (4, 2) m")
    f = _takeoff_thrust(rec, thrust, window)
    return None if f is None else (r * f[:, None]).sum(axis=0) / f.sum()
