"""The on-board estimate's error against motion capture in real flights, as the scenario
set models it (``control.disturbances.Disturbances.estimate_error``): per axis a first-order
Gauss-Markov process.

Over every flight's airborne phase, e = estimate - motion capture (m, the log's own
timing); the standard deviation per axis is the RMS of e pooled over the flights (its bias
included: the controller sees it too), and the correlation time the first lag at which e's
pooled autocorrelation (over the three axes) falls below 1/e. On the official split's
training flights: 2.2 / 2.0 / 0.95 cm and 0.47 s (held out: 1.8 / 1.8 / 0.94 cm and 0.28
s), ten times the scenario set's 2 mm of white noise, and slow: it moves the flown path
rather than averaging out. Part of it is timing: the on-board signals fit motion capture
best 15-35 ms later on most flights, which leaves about two thirds of the RMS; the fit
keeps the log's timing, the conservative reading.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from quadlab.control.calibration.vehicle_file import VehicleFile
from quadlab.control.errors import FlightLogError
from quadlab.control.flightlogs.record import FlightRecord

MAX_LAG = 5.0
"""s: the longest lag searched for the correlation time."""


@dataclass(frozen=True)
class EstimateErrorFit:
    """std: (3,) m per axis; time: correlation time, s; flights: how many were used."""

    std: tuple[float, float, float]
    time: float
    flights: int


def fit_estimate_error(records: list[FlightRecord]) -> EstimateErrorFit:
    """The Gauss-Markov model of the estimate's error over ``records`` (module docstring).

    Raises:
        FlightLogError: no flight has both an on-board estimate and motion capture.
    """
    errors, dts = [], []
    for rec in records:
        air = rec.phase("airborne")
        if rec.estimate_position is None or air is None:
            continue
        w = (rec.t >= air.start) & (rec.t <= air.end)
        e = (rec.estimate_position - rec.position)[w]
        e = e[np.all(np.isfinite(e), axis=1)]
        if len(e) > 1:
            errors.append(e)
            dts.append(float(np.median(np.diff(rec.t[w]))))
    if not errors:
        raise FlightLogError("no flight has an on-board estimate beside motion capture")
    dt = float(np.median(dts))
    stacked = np.concatenate(errors)
    std = np.sqrt(np.mean(stacked**2, axis=0))
    lags = int(MAX_LAG / dt)
    num = np.zeros(lags + 1)
    for e in errors:
        m = min(lags + 1, len(e))
        num[:m] += [float(np.sum(e[: len(e) - k] * e[k:])) for k in range(m)]
    rho = num / num[0]
    below = np.nonzero(rho < np.exp(-1.0))[0]
    time = float(below[0] * dt) if len(below) else MAX_LAG
    return EstimateErrorFit(
        (float(std[0]), float(std[1]), float(std[2])), max(time, dt), len(errors)
    )


def with_estimate_error(vfile: VehicleFile, records: list[FlightRecord]) -> VehicleFile:
    """``vfile`` with the estimate error fitted on ``records`` (its scenario set then flies
    it: ``VehicleFile.scenario_spreads``); unchanged when no flight has an estimate."""
    try:
        fit = fit_estimate_error(records)
    except FlightLogError:
        return vfile
    return replace(vfile, estimate_error=fit.std, estimate_error_time=fit.time)
