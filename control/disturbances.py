"""Disturbances and faults for simulated flights, all seeded and reproducible."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from quadlab.control.errors import ControlError

ESTIMATE_ERROR_TIME_MAX = 60.0
"""Longest correlation time of the estimate error accepted anywhere, s."""


def check_estimate_error(std: object, where: str) -> None:
    """ControlError naming ``where`` unless ``std`` is 3 deviations in [0, 1) m (the
    estimate error's, per axis: ``Disturbances``, ``ScenarioSpec``, the vehicle file)."""
    ok = isinstance(std, (tuple, list)) and len(std) == 3
    if not (ok and all(np.isfinite(x) and 0 <= x < 1 for x in std)):
        raise ControlError(f"{where}: expected 3 numbers in [0, 1) m, got {std!r}")


def check_estimate_error_time(time: object, where: str) -> None:
    """ControlError naming ``where`` unless ``time`` is a correlation time in (0, 60] s."""
    ok = isinstance(time, (int, float)) and not isinstance(time, bool)
    if not (ok and np.isfinite(time) and 0 < time <= ESTIMATE_ERROR_TIME_MAX):
        raise ControlError(
            f"{where}: expected a number in (0, {ESTIMATE_ERROR_TIME_MAX:g}] s, got {time!r}"
        )


@dataclass(frozen=True)
class Disturbances:
    """What the simulated world does to the vehicle (defaults: nothing).

    Attributes:
        wind: (3,) constant wind velocity, m/s (acts through drag).
        gust_std: standard deviation of gusts, m/s (a first-order Gauss-Markov process).
        gust_time_constant: correlation time of gusts, s.
        mass_error: fractional error of the true mass against the controller's model
            (0.1: the vehicle is 10 % heavier than the controller thinks).
        thrust_scale: (4,) per-rotor thrust factor, e.g. (1, 1, 0.85, 1) for a weak motor.
        position_noise, velocity_noise, attitude_noise, rate_noise: standard deviations of
            the measured state (m, m/s, rad, rad/s).
        latency: measurement delay, s (rounded to control periods).
        estimate_error: (3,) standard deviations of a slowly varying error of the measured
            position per axis, m: the on-board estimate against the truth, a first-order
            Gauss-Markov process (``calibration.estimator`` fits it to real flights).
        estimate_error_time: its correlation time, s.
        seed: random seed for gusts and noise.
    """

    wind: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gust_std: float = 0.0
    gust_time_constant: float = 1.0
    mass_error: float = 0.0
    thrust_scale: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    position_noise: float = 0.0
    velocity_noise: float = 0.0
    attitude_noise: float = 0.0
    rate_noise: float = 0.0
    latency: float = 0.0
    estimate_error: tuple[float, float, float] = (0.0, 0.0, 0.0)
    estimate_error_time: float = 0.5
    seed: int = 0

    def __post_init__(self) -> None:
        if len(self.wind) != 3 or not np.all(np.isfinite(self.wind)):
            raise ControlError(f"disturbances.wind: expected 3 finite numbers, got {self.wind!r}")
        if len(self.thrust_scale) != 4 or not all(0 <= s <= 2 for s in self.thrust_scale):
            raise ControlError(
                f"disturbances.thrust_scale: expected 4 numbers in [0, 2], got {self.thrust_scale!r}"
            )
        if not -0.9 < self.mass_error < 5:
            raise ControlError(
                f"disturbances.mass_error must be in (-0.9, 5), got {self.mass_error}"
            )
        for f in (
            "gust_std",
            "position_noise",
            "velocity_noise",
            "attitude_noise",
            "rate_noise",
            "latency",
        ):
            v = getattr(self, f)
            if not (np.isfinite(v) and v >= 0):
                raise ControlError(f"disturbances.{f} must be a finite number >= 0, got {v}")
        if not (np.isfinite(self.gust_time_constant) and self.gust_time_constant > 0):
            raise ControlError("disturbances.gust_time_constant must be > 0 s")
        check_estimate_error(self.estimate_error, "disturbances.estimate_error")
        check_estimate_error_time(self.estimate_error_time, "disturbances.estimate_error_time")

    def wind_series(self, n: int, dt: float) -> np.ndarray:
        """(n, 3) wind velocity per control period, m/s."""
        w = np.tile(np.asarray(self.wind, dtype=float), (n, 1))
        if self.gust_std > 0:
            from quadlab.control._kernels import first_order_filter

            rng = np.random.default_rng([self.seed, 1])
            a = np.exp(-dt / self.gust_time_constant)
            shocks = rng.normal(0.0, self.gust_std * np.sqrt(1 - a * a), (n, 3))
            w += first_order_filter(shocks, float(a))
        return w

    def noise_series(self, n: int, dt: float) -> np.ndarray:
        """(n, 13) additive noise on the measured (x, v, q, w) per control period of dt s:
        white noise, plus the estimate's Gauss-Markov error on the position."""
        rng = np.random.default_rng([self.seed, 2])
        out = np.zeros((n, 13))
        out[:, 0:3] = rng.normal(0.0, self.position_noise, (n, 3)) if self.position_noise else 0.0
        if any(self.estimate_error) and n:
            from scipy.signal import lfilter

            a = np.exp(-dt / self.estimate_error_time)
            std = np.asarray(self.estimate_error, dtype=float)
            first = np.random.default_rng([self.seed, 4]).normal(0.0, 1.0, (n, 3))
            shocks = first * np.sqrt(1.0 - a * a)
            shocks[0] = first[0]  # started in its stationary distribution
            out[:, 0:3] += lfilter([1.0], [1.0, -a], shocks, axis=0) * std
        out[:, 3:6] = rng.normal(0.0, self.velocity_noise, (n, 3)) if self.velocity_noise else 0.0
        out[:, 6:9] = (
            rng.normal(0.0, self.attitude_noise / 2, (n, 3)) if self.attitude_noise else 0.0
        )
        out[:, 10:13] = rng.normal(0.0, self.rate_noise, (n, 3)) if self.rate_noise else 0.0
        return out
