"""The rigid body's motor lag and rotor drag from real flights, by equation error (after
the thrust curve, ``calibration.thrust``; before any replay).

**Motor time constant.** The vertical acceleration lags the thrust the logged duty and
battery give (``thrust.ThrustFit.thrust``). With the thrust passed through a first-order lag
of time constant tau and smoothed as the acceleration is (the smoothing the Savitzky-Golay
second derivative of ``metrics.SMOOTHING`` makes of an acceleration, ``_as_acceleration``;
the two filters commute),

    a_z + g = R33 / m * lag_tau(sum over the motors of F(v_i)),

and tau is the least-squares value over every training sample: the sum of squares is
tabulated per flight on a TAU_GRID and the minimum refined by a parabola through its three
nearest grid points. On the official split's training flights it is 28.8 +- 5.1 ms (the
default body says 72 ms).

**Rotor drag.** Thrust acts along the body z axis, so the body-frame horizontal specific
force R^T (a + g e3), x and y, is what drag makes of the motion (the plant's rotor drag,
``control._kernels``: per rotor -k_d w_i v_body). With w_i the rotor speed that gives the
logged thrust (sqrt(F(v_i) / k_thrust)),

    m (R^T (a + g e3))_xy = -s k_d (sum of w_i) v_body,xy + b_flight,

with s the rotor drag as a multiple of the default body's and b_flight a constant body-frame
force per flight (the motion-capture body frame's small tilt against the thrust axis;
fitted and dropped). s is linear least squares over every training sample. On the official
split: 1.55 (the replay refinement, ``calibration.refine``, found 1.56 by simulation error
on the same flights).

**Rotor height.** The rotor drag acts at the hubs, ``h`` above the centre of mass, so it
makes a moment r x f = (-h f_y, h f_x, 0) with f the body-frame rotor drag above. Below
the attitude loop's bandwidth the motors' torque holds the body against it: with each
motor's thrust lagged by the fitted tau and tau_m = sum over the rotors of r_xy x F_i,

    tau_m,x = h f_y + c_x,flight,  tau_m,y = -h f_x + c_y,flight,

both sides low-passed below MOMENT_CUTOFF (zero phase), c a constant torque per flight
(the centre of mass off the board's centre, unequal motors; fitted and dropped). h is
linear least squares over every training sample; the body's angular acceleration, left
out, moves it 0.4 % with the default inertia. On the official split: 2.4 cm above, with a
correlation of 0.96 between the two sides (one value for every flight that moves, 2.1-2.6
cm each). The moment scales with the arm the torques are computed with
(``VehicleParams.arm``), and the motors' torque with the thrust curve's slope: the height
is identified against the curve (fitted on all 35 shared flights, 10 % shallower at hover,
it is 2.15 cm: the same moment against the motors' torque), so its bootstrap spread, with
the curve held, understates it by the curve's spread.

Spreads: a flight-level bootstrap (flights resampled; their samples are correlated).
Accelerations and velocities are the motion-capture position differentiated (Savitzky-
Golay), over ``metrics.fit_window`` with every motor running.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from quadlab.control.calibration.thrust import BOOTSTRAP, ThrustFit
from quadlab.control.calibration.vehicle_file import VehicleFile
from quadlab.control.errors import FlightLogError
from quadlab.control.flightlogs.metrics import (
    SMOOTHING,
    fit_window,
    smoothed,
    tilt_cosine,
    vertical_acceleration,
)
from quadlab.control.flightlogs.record import FlightRecord
from quadlab.control.vehicle import CRAZYFLIE, GRAVITY, VehicleParams

TAU_GRID = np.arange(0.0, 0.2005, 0.001)
"""s: the motor time constants tabulated (0 to 200 ms, 1 ms apart)."""
MOMENT_CUTOFF = 1.0
"""Hz: the rotor height's moment balance is fitted below this (a second-order Butterworth
low-pass run forwards and backwards on both sides): the attitude loop holds the body level
against slow moments, while the logged duty's faster torque (the rate loop's) is
aliased at 100 Hz and hardly correlates with the body's angular acceleration."""
MOMENT_MIN_SAMPLES = 20
"""A flight with fewer fit samples gives the rotor height no rows (the zero-phase filter
needs more than its padding)."""

IDENTIFIABLE = (
    "; rotor_height against the cubic's slope (the flights fix the drag's moment against the"
    " motors' torque); the inertia not at all (the 100 Hz duty's fast torque hardly"
    " correlates with the angular acceleration)"
)
"""What the body fit adds to a vehicle file's ``identifiable``."""


@dataclass(frozen=True)
class BodyFit:
    """The body fit (module docstring).

    Attributes:
        motor_time_constant, motor_time_constant_std: s.
        rotor_drag_scale, rotor_drag_scale_std: multiples of the default body's rotor drag.
        rotor_height, rotor_height_std: m above the centre of mass.
        train, held_out: per side, {'az': flight -> its vertical-acceleration RMSE with
            the fitted lag, 'drag': flight -> its horizontal body-frame specific-force RMSE
            with the fitted drag, 'no_drag': the same with none} (m/s^2), and
            {'moment': flight -> the low-passed roll and pitch torque's RMSE with the fitted
            rotor height, 'no_moment': the same at the centre of mass} (N m).
    """

    motor_time_constant: float
    motor_time_constant_std: float
    rotor_drag_scale: float
    rotor_drag_scale_std: float
    rotor_height: float = 0.0
    rotor_height_std: float = float("nan")
    train: dict[str, dict[str, float]] = field(default_factory=dict)
    held_out: dict[str, dict[str, float]] = field(default_factory=dict)

    def apply(self, vfile: VehicleFile) -> VehicleFile:
        """``vfile`` with the fitted motor time constant, rotor drag and rotor height, their
        spreads (``refined_std``; none from a single flight) and the fit's residuals
        (``residuals['body']``)."""
        std = dict(vfile.refined_std or {})
        keys = ("motor_time_constant", "rotor_drag_scale", "rotor_height")
        for key in keys:  # a spread needs two flights
            value = getattr(self, key + "_std")
            if np.isfinite(value):
                std[key] = value
            else:
                std.pop(key, None)
        res = dict(vfile.residuals)
        res["body"] = {"train": self.train, "held_out": self.held_out}
        return replace(
            vfile,
            motor_time_constant=self.motor_time_constant,
            rotor_drag_scale=self.rotor_drag_scale,
            rotor_height=self.rotor_height,
            refined_std=std,
            residuals=res,
            identifiable=_with_identifiable(vfile.identifiable),
        )


def _with_identifiable(text: str) -> str:
    """A vehicle file's ``identifiable`` with the body fit's words (once)."""
    if IDENTIFIABLE in text:
        return text
    return text + IDENTIFIABLE if text else IDENTIFIABLE.removeprefix("; ")


def _as_acceleration(rec: FlightRecord, x: np.ndarray) -> np.ndarray:
    """x (N,), a signal in the units of an acceleration, smoothed as the motion-capture
    accelerations are: the Savitzky-Golay second derivative's kernel h2 is (1, -2, 1) / dt^2
    (the second difference) convolved with a smoothing kernel K (h2 sums to zero and has no
    first moment, so the division is exact), and K applied to an acceleration is what h2
    does to the positions it came from (to the second difference's O(dt^2))."""
    from scipy.signal import savgol_coeffs

    dt = float(np.median(np.diff(rec.t)))
    h2 = savgol_coeffs(*SMOOTHING, deriv=2, delta=dt, use="conv")
    k = np.polydiv(h2, [1.0, -2.0, 1.0])[0] * dt * dt
    return np.convolve(x, k, mode="same")


def _lag(x: np.ndarray, dt: float, tau: float) -> np.ndarray:
    """x (N,) through a first-order lag of time constant tau (s), sampled every dt (s),
    started in steady state: the exact discretisation for an input linear between its
    samples (a logged signal is a sampled one, not one held for a sample; holding it would
    shift the output half a sample early and the fitted lag half a sample long)."""
    if tau <= 0.0:
        return x.copy()
    from scipy.signal import lfilter

    a = float(np.exp(-dt / tau))
    b1 = 1.0 - tau / dt * (1.0 - a)
    b0 = (1.0 - a) - b1
    return lfilter([b1, b0], [1.0, -a], x, zi=[(1.0 - b1) * x[0]])[0]


def _sel(rec: FlightRecord) -> np.ndarray:
    return fit_window(rec) & np.all(rec.duty > 0, axis=1)


def _lag_table(rec: FlightRecord, thrust: ThrustFit) -> np.ndarray:
    """(len(TAU_GRID),) the flight's sum of squared vertical-acceleration errors at each
    tabulated motor time constant."""
    sel = _sel(rec)
    az = vertical_acceleration(rec)
    f = thrust.thrust(thrust.motor_volts(rec.duty, rec.vbat[:, None])).sum(axis=1)
    r33 = tilt_cosine(rec)
    dt = float(np.median(np.diff(rec.t)))
    fs = _as_acceleration(rec, f)  # both filters are linear and time-invariant: they commute
    out = np.empty(len(TAU_GRID))
    for k, tau in enumerate(TAU_GRID):
        pred = _lag(fs, dt, tau) / thrust.mass * r33 - GRAVITY
        out[k] = float(np.sum((pred - az)[sel] ** 2))
    return out


def _minimum(table: np.ndarray) -> float:
    """The tabulated curve's minimum (s): the parabola through the grid minimum and its two
    neighbours (the grid's end where the minimum lies there)."""
    k = int(np.argmin(table))
    if k == 0 or k == len(table) - 1:
        return float(TAU_GRID[k])
    y0, y1, y2 = table[k - 1], table[k], table[k + 1]
    den = y0 - 2.0 * y1 + y2
    step = TAU_GRID[1] - TAU_GRID[0]
    return float(TAU_GRID[k] + (0.5 * (y0 - y2) / den * step if den > 0 else 0.0))


def _drag_force(body: VehicleParams, f: np.ndarray, vb: np.ndarray) -> np.ndarray:
    """(n, 2) N: ``body``'s rotor drag, x and y in the body frame, on the body-frame air
    speeds vb (n, 3) m/s of rotors making f (n, 4) N each (their speeds sqrt(f / k_thrust),
    the plant's per-rotor -k_d w v_body summed)."""
    w = np.sqrt(np.maximum(f, 0.0) / body.k_thrust).sum(axis=1)
    return -body.rotor_drag[0] * w[:, None] * vb[:, :2]


def _drag_rows(
    rec: FlightRecord, thrust: ThrustFit, body: VehicleParams
) -> tuple[np.ndarray, np.ndarray]:
    """(x (2n,), y (2n,)) of one flight, each with its per-axis mean removed (the flight's
    constant body-frame force): x the default body's rotor drag force per unit scale, y
    the measured body-frame horizontal force (N), x and y stacked."""
    sel = _sel(rec)
    a = smoothed(rec, rec.position, 2)[sel]
    v = smoothed(rec, rec.position, 1)[sel]
    from scipy.spatial.transform import Rotation

    rot = Rotation.from_quat(rec.quaternion[sel]).as_matrix()  # [x, y, z, w], normalised
    spec = np.einsum("nji,nj->ni", rot, a + np.array([0.0, 0.0, GRAVITY]))
    vb = np.einsum("nji,nj->ni", rot, v)
    f = thrust.thrust(thrust.motor_volts(rec.duty[sel], rec.vbat[sel, None]))
    x = _drag_force(body, f, vb)
    y = thrust.mass * spec[:, :2]
    x, y = x - x.mean(axis=0), y - y.mean(axis=0)
    return x.ravel(), y.ravel()


def _moment_rows(
    rec: FlightRecord, thrust: ThrustFit, body: VehicleParams, tau: float, scale: float
) -> tuple[np.ndarray, np.ndarray]:
    """(x (2n,), y (2n,)) of one flight (module docstring, rotor height): x the moment
    balance's side per metre of rotor height, (f_y, -f_x) with f the body-frame rotor drag
    of ``scale`` times ``body``'s (N), y the motors' roll and pitch torque from the logged
    duty, each motor's thrust lagged by ``tau`` (s) (N m); both low-passed below
    MOMENT_CUTOFF over the span of the fit's samples, each axis's mean removed, x and y
    stacked."""
    from quadlab.control.firmware import ROTOR_MOTORS
    from scipy.signal import butter, sosfiltfilt
    from scipy.spatial.transform import Rotation

    sel = _sel(rec)
    idx = np.flatnonzero(sel)
    if len(idx) < MOMENT_MIN_SAMPLES:  # too short to filter: the flight adds no rows
        return np.zeros(0), np.zeros(0)
    span = slice(int(idx[0]), int(idx[-1]) + 1)
    dt = float(np.median(np.diff(rec.t)))
    volts = thrust.motor_volts(rec.duty[span], rec.vbat[span, None])
    f = np.nan_to_num(np.maximum(thrust.thrust(volts), 0.0))[:, list(ROTOR_MOTORS)]
    lagged = np.column_stack([_lag(f[:, i], dt, tau) for i in range(4)])
    r = body.rotor_positions
    torque = np.column_stack([lagged @ r[:, 1], -(lagged @ r[:, 0])])
    rot = Rotation.from_quat(rec.quaternion[span]).as_matrix()
    vb = np.einsum("nji,nj->ni", rot, smoothed(rec, rec.position, 1)[span])
    drag = scale * _drag_force(body, lagged, vb)
    sos = butter(2, MOMENT_CUTOFF, fs=1.0 / dt, output="sos")
    keep = sel[span]
    x = sosfiltfilt(sos, np.column_stack([drag[:, 1], -drag[:, 0]]), axis=0)[keep]
    y = sosfiltfilt(sos, torque, axis=0)[keep]
    x, y = x - x.mean(axis=0), y - y.mean(axis=0)
    return x.ravel(), y.ravel()


def _residuals(
    records: list[FlightRecord],
    thrust: ThrustFit,
    body: VehicleParams,
    tau: float,
    scale: float,
    height: float,
) -> dict[str, dict[str, float]]:
    """Per flight (file name): the vertical-acceleration RMSE with the lag ``tau`` and the
    horizontal body-frame specific-force RMSE with the drag ``scale`` and with none
    (m/s^2), the low-passed torque's RMSE with the rotor ``height`` and with none (N m)."""
    k = int(np.argmin(np.abs(TAU_GRID - tau)))
    out: dict[str, dict[str, float]] = {
        "az": {},
        "drag": {},
        "no_drag": {},
        "moment": {},
        "no_moment": {},
    }
    for r in records:
        name = Path(r.source).name
        out["az"][name] = float(np.sqrt(_lag_table(r, thrust)[k] / _sel(r).sum()))
        x, y = _drag_rows(r, thrust, body)
        out["drag"][name] = float(np.sqrt(np.mean((scale * x - y) ** 2)) / thrust.mass)
        out["no_drag"][name] = float(np.sqrt(np.mean(y**2)) / thrust.mass)
        xm, ym = _moment_rows(r, thrust, body, tau, scale)
        if len(ym):
            out["moment"][name] = float(np.sqrt(np.mean((height * xm - ym) ** 2)))
            out["no_moment"][name] = float(np.sqrt(np.mean(ym**2)))
    return out


def fit_body(
    records: list[FlightRecord],
    thrust: ThrustFit,
    body: VehicleParams = CRAZYFLIE,
    held_out: list[FlightRecord] | None = None,
) -> BodyFit:
    """Fit the motor time constant, the rotor drag scale and the rotor height on
    ``records`` with the thrust curve ``thrust`` (module docstring), judged on
    ``held_out``; ``body`` gives the default rotor drag, the rotor thrust coefficient and
    the arm.

    Raises:
        FlightLogError: no flight, a flight without motion capture, duty or battery, or
            flights without horizontal motion (the drag is not identifiable).
    """
    if not records:
        raise FlightLogError("the body fit needs at least one flight")
    for rec in [*records, *(held_out or [])]:
        for name in ("position", "quaternion", "duty", "vbat"):
            if getattr(rec, name) is None:
                raise FlightLogError(
                    f"{rec.source}: no {name}: the body fit needs motion capture, duty and battery"
                )
    tables = np.array([_lag_table(r, thrust) for r in records])
    rows = [_drag_rows(r, thrust, body) for r in records]
    sxx = np.array([x @ x for x, _ in rows])
    sxy = np.array([x @ y for x, y in rows])
    if not sxx.sum() > 0:
        raise FlightLogError("the body fit needs flights that move: the drag is not identifiable")
    tau = _minimum(tables.sum(axis=0))
    scale = float(sxy.sum() / sxx.sum())
    moments = [_moment_rows(r, thrust, body, tau, scale) for r in records]
    mxx = np.array([x @ x for x, _ in moments])
    mxy = np.array([x @ y for x, y in moments])
    height = float(np.clip(mxy.sum() / mxx.sum(), -body.arm, body.arm)) if mxx.sum() > 0 else 0.0
    rng = np.random.default_rng(0)
    taus, scales, heights = [], [], []
    for _ in range(BOOTSTRAP if len(records) > 1 else 0):
        pick = rng.integers(0, len(records), len(records))
        taus.append(_minimum(tables[pick].sum(axis=0)))
        scales.append(sxy[pick].sum() / sxx[pick].sum())
        if mxx[pick].sum() > 0:
            heights.append(mxy[pick].sum() / mxx[pick].sum())
    train = _residuals(records, thrust, body, tau, scale, height)
    test = _residuals(held_out or [], thrust, body, tau, scale, height)

    def spread(values: list[float]) -> float:
        return float(np.std(values)) if values else float("nan")

    return BodyFit(
        motor_time_constant=tau,
        motor_time_constant_std=spread(taus),
        rotor_drag_scale=scale,
        rotor_drag_scale_std=spread(scales),
        rotor_height=height,
        rotor_height_std=spread(heights),
        train=train,
        held_out=test,
    )


def summary(fit: BodyFit) -> dict[str, Any]:
    """JSON-ready: the parameters with their spreads and each side's mean and largest
    residuals (m/s^2; the torque's N m; a side without flights is empty, a figure no flight
    gave is NaN)."""

    def side(rows: dict[str, dict[str, float]]) -> dict[str, float]:
        if not rows or not rows["az"]:
            return {}
        out: dict[str, float] = {}
        for k, v in rows.items():
            x = list(v.values())
            out[f"{k}_mean"] = float(np.mean(x)) if x else float("nan")
            out[f"{k}_max"] = float(np.max(x)) if x else float("nan")
        return out

    return {
        "motor_time_constant": fit.motor_time_constant,
        "motor_time_constant_std": fit.motor_time_constant_std,
        "rotor_drag_scale": fit.rotor_drag_scale,
        "rotor_drag_scale_std": fit.rotor_drag_scale_std,
        "rotor_height": fit.rotor_height,
        "rotor_height_std": fit.rotor_height_std,
        "train": side(fit.train),
        "held_out": side(fit.held_out),
    }
