"""The simulation-error refinement: the rigid body's parameters fitted to closed-loop
replays of real flights (``control.replay``), after the thrust curve's equation-error fit
(``calibration.thrust``).

Each training flight is replayed free-running through its firmware controller on the
calibrated drone for the first ``window`` s of its airborne phase; the residuals are the
simulated minus the motion-capture positions at 10 Hz (m), stacked over the flights, and
``scipy.optimize.least_squares`` (trust-region reflective, bounded, finite-difference
Jacobian) fits

- ``motor_time_constant``: the first-order motor lag, s;
- ``inertia_scale``: the inertia as a multiple of the default body's (a torque scale: the
  firmware's controllers compute torques for the body they were compiled for);
- ``rotor_drag_scale``: the rotor drag (linear in the air speed) as a multiple of the
  default body's.

The standard deviations come from the Jacobian at the fit, (J^T J)^-1 s^2 with s^2 the
residual variance per degree of freedom. Successive samples of one flight are correlated,
so these understate the spread; they say which parameters the replays pin down (a
parameter whose deviation is as large as its range is not identifiable from these flights).
A command delay is not fitted: it is an integer number of firmware ticks, and a setpoint
delay of 30-60 ms made the held-out replays worse (0.106 -> 0.107-0.111 m mean), as a
shorter motor lag made them better.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from quadlab.control.calibration.vehicle_file import VehicleFile
from quadlab.control.errors import ControlError
from quadlab.control.flightlogs.record import FlightRecord
from quadlab.control.vehicle import CRAZYFLIE
from quadlab.control.worker_pool import worker_pool

PARAMETERS = ("motor_time_constant", "inertia_scale", "rotor_drag_scale")
"""What the refinement fits, in this order."""
START = np.array([CRAZYFLIE.motor_time_constant, 1.0, 1.0])
"""The default body's values: where the fit starts when the vehicle file has none of its
own (``_start``)."""
LOWER = np.array([0.005, 0.3, 0.0])
UPPER = np.array([0.3, 3.0, 5.0])
"""Bounds of the fit (s, multiple, multiple)."""
WINDOW = 10.0
"""s of each flight's airborne phase replayed by the fit (the first; the issue's first-10-s
figure)."""
SAMPLE_EVERY = 10
"""Residuals at every tenth log sample (10 Hz for NanoBench's 100 Hz)."""


@dataclass(frozen=True)
class ReplayFit:
    """A refinement's result (SI units).

    Attributes:
        values: (3,) the fitted PARAMETERS; std: (3,) their standard deviations.
        window: s of each airborne phase the fit replayed.
        train, held_out: flight name -> replay position RMSE (m) over the fit's window, at
            the fit; ``before``: the same for the training flights before it.
        evaluations: replays of the whole training set the solver asked for.
        wall_time: s.
    """

    values: np.ndarray
    std: np.ndarray
    window: float = WINDOW
    train: dict[str, float] = field(default_factory=dict)
    held_out: dict[str, float] = field(default_factory=dict)
    before: dict[str, float] = field(default_factory=dict)
    evaluations: int = 0
    wall_time: float = 0.0

    def summaries(self) -> dict[str, dict[str, float]]:
        """Mean and max replay RMSE (m) of the training flights before and after the fit and
        of the held-out ones at it (each present only with flights)."""
        sets = (("train_before", self.before), ("train", self.train), ("held_out", self.held_out))
        return {k: _summary(v) for k, v in sets if v}

    def apply(self, vfile: VehicleFile) -> VehicleFile:
        """``vfile`` with the fitted parameters, their deviations and the replay figures."""
        named = dict(zip(PARAMETERS, (float(v) for v in self.values), strict=True))
        res = dict(vfile.residuals)
        res["replay"] = {
            "window_s": self.window,
            "train_before": self.before,
            "train": self.train,
            "held_out": self.held_out,
            "summary": self.summaries(),
        }
        std = dict(zip(PARAMETERS, (float(s) for s in self.std), strict=True))
        return replace(vfile, **named, refined_std=std, residuals=res)


def _summary(rows: dict[str, float]) -> dict[str, float]:
    v = np.array(list(rows.values()))
    return {"mean": float(v.mean()), "max": float(v.max()), "flights": len(v)}


def _residuals_one(args: tuple[FlightRecord, VehicleFile, np.ndarray, float]) -> np.ndarray:
    """Simulated minus real positions (3 n,) of one flight's replay with parameters x over
    the first ``window`` s of its airborne phase, the controller on the true state (as the
    refinement's README figures were measured; the replay's default sees the estimate's
    error)."""
    from quadlab.control.replay import replay

    rec, vfile, x, window = args
    trial = replace(vfile, **dict(zip(PARAMETERS, (float(v) for v in x), strict=True)))
    res = replay(rec, vehicle=trial, duration=window, estimate_error=False)
    w = (rec.t >= res.window[0]) & (rec.t <= res.window[1])
    tt = rec.t[w][::SAMPLE_EVERY]
    sim = np.column_stack([np.interp(tt, res.t, res.states[:, k]) for k in range(3)])
    return (sim - rec.position[w][::SAMPLE_EVERY]).ravel()


class _Replays:
    """The residuals of a set of flights for a parameter vector, flown in ``pool``'s worker
    processes (or here without one); counts the calls."""

    def __init__(self, vfile: VehicleFile, records: list[FlightRecord], pool: Any, window: float):
        self.vfile, self.records, self.pool, self.window = vfile, records, pool, window
        self.calls = 0

    def per_flight(self, x: np.ndarray) -> list[np.ndarray]:
        self.calls += 1
        x = np.asarray(x, dtype=float)
        jobs = [(r, self.vfile, x, self.window) for r in self.records]
        if self.pool is None:
            return [_residuals_one(j) for j in jobs]
        return list(self.pool.map(_residuals_one, jobs))

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return np.concatenate(self.per_flight(x))


def _rmse(parts: list[np.ndarray]) -> list[float]:
    return [float(np.sqrt(np.mean(np.sum(p.reshape(-1, 3) ** 2, axis=1)))) for p in parts]


def _start(vfile: VehicleFile) -> np.ndarray:
    """(3,) where the fit starts: ``vfile``'s own values of PARAMETERS where it has them
    (the equation-error body fit's, ``calibration.body``), else START; inside the bounds."""
    own = [getattr(vfile, n) for n in PARAMETERS]
    x0 = np.array([START[i] if v is None else float(v) for i, v in enumerate(own)])
    return np.clip(x0, LOWER, UPPER)


def refine(
    vfile: VehicleFile,
    train: list[FlightRecord],
    held_out: list[FlightRecord] | None = None,
    *,
    processes: int = 2,
    max_evaluations: int = 40,
    window: float = WINDOW,
) -> ReplayFit:
    """Fit PARAMETERS to the replays of ``train`` (module docstring) on the drone of
    ``vfile`` (its thrust curve and mass), judged on ``held_out``; ``processes`` worker
    processes fly them, ``max_evaluations`` bounds the solver's residual evaluations (each
    a replay of every training flight's first ``window`` s).

    Raises:
        ControlError: no training flight, or a flight the replay cannot fly (named).
        FirmwareMissing: the firmware bindings are not installed (before any replay).
    """
    from quadlab.control.firmware import firmware_module
    from scipy.optimize import least_squares

    if not train:
        raise ControlError("the replay refinement needs at least one training flight")
    firmware_module()  # the replays fly the firmware's controllers: say so at once
    t0 = time.perf_counter()
    names = [Path(r.source).name for r in train]
    pool = worker_pool(processes) if processes > 1 else None
    try:
        fit_set = _Replays(vfile, train, pool, window)
        x0 = _start(vfile)
        before = dict(zip(names, _rmse(fit_set.per_flight(x0)), strict=True))
        sol = least_squares(
            fit_set,
            x0,
            bounds=(LOWER, UPPER),
            x_scale=np.array([0.02, 0.2, 0.5]),
            diff_step=0.05,
            max_nfev=max_evaluations,
        )
        after = dict(zip(names, _rmse(fit_set.per_flight(sol.x)), strict=True))
        held: dict[str, float] = {}
        if held_out:
            parts = _Replays(vfile, held_out, pool, window).per_flight(sol.x)
            held = dict(zip([Path(r.source).name for r in held_out], _rmse(parts), strict=True))
    finally:
        if pool is not None:
            pool.shutdown()
    dof = max(sol.fun.size - len(x0), 1)
    s2 = float(sol.fun @ sol.fun) / dof
    try:
        cov = np.linalg.inv(sol.jac.T @ sol.jac) * s2
        std = np.sqrt(np.maximum(np.diag(cov), 0.0))
    except np.linalg.LinAlgError:
        std = np.full(len(x0), np.inf)
    return ReplayFit(
        window=window,
        values=sol.x,
        std=std,
        train=after,
        held_out=held,
        before=before,
        evaluations=fit_set.calls,
        wall_time=time.perf_counter() - t0,
    )


def summary(fit: ReplayFit) -> dict[str, Any]:
    """JSON-ready: the parameters with their deviations and the replay figures' means."""
    return {
        "parameters": {
            n: {"value": float(v), "std": float(s)}
            for n, v, s in zip(PARAMETERS, fit.values, fit.std, strict=True)
        },
        "window_s": fit.window,
        **fit.summaries(),
        "evaluations": fit.evaluations,
        "wall_time": fit.wall_time,
    }
