"""Error metrics of a model against a recorded flight, in one place (the shapes of
``../shared/flight-logs/score_replay.py``, the acceptance check's)."""

from __future__ import annotations

import numpy as np
from quadlab.control.flightlogs.record import FlightRecord

SMOOTHING = (15, 3)
"""Savitzky-Golay window (samples) and order of the motion-capture accelerations."""
EDGE = 0.5
"""s left out at each end of the airborne phase for accelerations (take-off and landing
transients)."""


def smoothed(rec: FlightRecord, x: np.ndarray, deriv: int = 0) -> np.ndarray:
    """x (N, ...) sampled at ``rec.t``, smoothed (Savitzky-Golay, SMOOTHING, along the
    first axis) and differentiated ``deriv`` times (per s^deriv): the motion-capture
    velocities and accelerations the fits use."""
    from scipy.signal import savgol_filter

    dt = float(np.median(np.diff(rec.t)))
    return savgol_filter(x, *SMOOTHING, deriv=deriv, delta=dt, axis=0)


def vertical_acceleration(rec: FlightRecord) -> np.ndarray:
    """(N,) m/s^2: the motion-capture height differentiated twice (``smoothed``)."""
    return smoothed(rec, rec.position[:, 2], 2)


def fit_window(rec: FlightRecord) -> np.ndarray:
    """(N,) bool: the airborne phase less EDGE at each end, where duty and battery are
    usable (finite, duty <= 65535, battery above 2.5 V)."""
    air = rec.window("airborne")
    p = rec.phase("airborne")
    sel = air & (rec.t >= p.start + EDGE) & (rec.t <= p.end - EDGE)
    ok = np.all(np.isfinite(rec.duty), axis=1) & np.all(rec.duty <= 65535, axis=1)
    return sel & ok & np.isfinite(rec.vbat) & (rec.vbat > 2.5)


def tilt_cosine(rec: FlightRecord) -> np.ndarray:
    """(N,) R33, the body z axis's vertical component, from the motion-capture quaternion."""
    q = rec.quaternion
    return 1.0 - 2.0 * (q[:, 0] ** 2 + q[:, 1] ** 2)


def hover_mask(rec: FlightRecord, az: np.ndarray) -> np.ndarray:
    """(N,) bool: samples in hover (|v| < 0.1 m/s and |a| < 0.5 m/s^2) inside fit_window."""
    ax, ay = smoothed(rec, rec.position[:, :2], 2).T
    speed = np.linalg.norm(rec.velocity, axis=1)
    return fit_window(rec) & (speed < 0.1) & (np.sqrt(ax**2 + ay**2 + az**2) < 0.5)


def rmse(a: np.ndarray) -> float:
    """Root mean square of a (N,) or of the norms of a (N, 3)."""
    a = np.asarray(a, dtype=float)
    if a.ndim > 1:
        a = np.linalg.norm(a, axis=1)
    return float(np.sqrt(np.mean(a**2)))
