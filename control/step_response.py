"""Step responses from hover (the report's Figure 2): rise, settling, overshoot, error.

With the report's default gains (T_s = 1.627 s, w_n = 2 pi / T_s = 3.86 rad/s, Kp = 0.6
w_n^2 = 8.95 1/s^2, Kd = 0.7 * 2 w_n = 5.41 1/s, i.e. damping Kd / (2 sqrt(Kp)) = 0.90)
a simulated 0.5 m z step from hover gives a 10-90 % rise of 0.92 s, a 2 % settling time
of 1.76 s and no overshoot (x step: 0.65 s, 2.03 s); tests hold these within stated bounds. The report's own simulation figures, rise about 1.1 s and
settling about 0.5 s, do not fit together: a step cannot settle within 2 % before it has
risen to 90 %, so its "settling time" cannot be the usual 2 % one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from quadlab.control.controller import SE3Controller
from quadlab.control.errors import ControlError
from quadlab.control.simulator import FlightLog, simulate
from quadlab.control.vehicle import CRAZYFLIE, VehicleParams


class StepReference:
    """Hold ``start`` until ``t_step`` (s), then ``start + step`` (m), all derivatives zero."""

    def __init__(
        self, start: np.ndarray, step: np.ndarray, t_step: float = 0.5, duration: float = 5.0
    ) -> None:
        self.start = np.asarray(start, dtype=float)
        self.step = np.asarray(step, dtype=float)
        self.t_step = float(t_step)
        self.duration = float(duration)

    def evaluate(self, t: float | np.ndarray, order: int = 0) -> np.ndarray:
        """(3,) or (N, 3) position (order 0) or zeros."""
        ta = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.zeros((len(ta), 3))
        if order == 0:
            out[:] = self.start
            out[ta >= self.t_step] += self.step
        return out[0] if np.ndim(t) == 0 else out

    def yaw(self, t: float | np.ndarray, order: int = 0) -> float | np.ndarray:
        """Zero heading."""
        return 0.0 if np.ndim(t) == 0 else np.zeros(len(np.atleast_1d(t)))


@dataclass(frozen=True)
class StepMetrics:
    """rise_time (10-90 %), settling_time (2 % band), overshoot (fraction), steady_state_error (m)."""

    axis: str
    size: float
    rise_time: float
    settling_time: float
    overshoot: float
    steady_state_error: float

    def as_dict(self) -> dict:
        return {
            k: getattr(self, k)
            for k in (
                "axis",
                "size",
                "rise_time",
                "settling_time",
                "overshoot",
                "steady_state_error",
            )
        }


def step_metrics(
    t: np.ndarray, y: np.ndarray, size: float, t_step: float, axis: str = "z"
) -> StepMetrics:
    """Figures of a step of ``size`` applied at ``t_step`` from the response y(t) (offset removed)."""
    m = t >= t_step
    tt, yy = t[m] - t_step, y[m] / size

    def first(cond: np.ndarray) -> float:
        idx = np.nonzero(cond)[0]
        return float(tt[idx[0]]) if len(idx) else float("nan")

    rise = first(yy >= 0.9) - first(yy >= 0.1)
    outside = np.nonzero(np.abs(yy - 1.0) > 0.02)[0]
    settle = (
        float(tt[outside[-1] + 1])
        if len(outside) and outside[-1] + 1 < len(tt)
        else (0.0 if not len(outside) else float("nan"))
    )
    return StepMetrics(
        axis,
        float(size),
        rise,
        settle,
        float(max(yy.max() - 1.0, 0.0)),
        float(abs(yy[-1] - 1.0) * abs(size)),
    )


def step_response(
    axis: str = "z",
    size: float = 0.5,
    controller: SE3Controller | None = None,
    vehicle: VehicleParams = CRAZYFLIE,
    duration: float = 6.0,
    t_step: float = 0.5,
) -> tuple[StepMetrics, FlightLog]:
    """Simulate a step of ``size`` m along ``axis`` ("x", "y" or "z") from hover at 1 m."""
    if axis not in ("x", "y", "z"):
        raise ControlError(f"axis must be x, y or z, got {axis!r}")
    i = "xyz".index(axis)
    step = np.zeros(3)
    step[i] = size
    ref = StepReference(np.array([0.0, 0.0, 1.0]), step, t_step, duration)
    log = simulate(
        ref, None, vehicle=vehicle, controller=controller, t_final=duration, settle_time=0.0
    )
    y = log.states[:, i] - ref.start[i]
    return step_metrics(log.t, y, size, t_step, axis), log


def plot_step_response(log: FlightLog, metrics: StepMetrics, ax=None):
    """Reference and flown position along the step's axis against time; returns (fig, ax)."""
    import matplotlib.pyplot as plt

    i = "xyz".index(metrics.axis)
    if ax is None:
        fig, ax = plt.subplots(figsize=(6, 3.5))
    else:
        fig = ax.figure
    ax.plot(log.t, log.reference[:, i], "k--", lw=1, label="reference")
    ax.plot(log.t, log.states[:, i], lw=1.5, label="simulated")
    ax.set_xlabel("t (s)")
    ax.set_ylabel(f"{metrics.axis} (m)")
    ax.set_title(
        f"{metrics.axis} step: rise {metrics.rise_time:.2f} s, settling {metrics.settling_time:.2f} s, "
        f"overshoot {100 * metrics.overshoot:.1f} %"
    )
    ax.legend()
    return fig, ax
