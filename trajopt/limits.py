"""Dynamic limits of a quadrotor, checked on dense samples through differential flatness.

For a flat trajectory p(t) the thrust per unit mass is f = p'' + g e_z; its magnitude is the
collective thrust ratio's numerator, its angle from e_z the tilt, and the body rates
perpendicular to the thrust axis are |j - (j . z_b) z_b| / |f| with z_b = f / |f| and j the
jerk (the yaw rate adds about z_b). Defaults are the Crazyflie 2.0's: 4 k_thrust w_max^2 / m
= 4 * 2.3e-8 * 2500^2 / 0.030 = 19.17 m/s^2, with a fraction left to the controller.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from quadlab.trajopt.errors import TrajoptError
from quadlab.trajopt.trajectory import PiecewisePolynomial

GRAVITY = 9.81
CRAZYFLIE_MAX_THRUST_ACCEL = 4 * 2.3e-8 * 2500.0**2 / 0.030  # 19.17 m/s^2


@dataclass(frozen=True)
class DynamicLimits:
    """Limits a trajectory must keep (SI units).

    Attributes:
        max_thrust_accel: full collective thrust per unit mass, m/s^2.
        thrust_fraction: share of it the trajectory may use (the rest is left to the
            controller), in (0, 1].
        max_speed: m/s. max_tilt: rad, angle of the thrust from vertical.
        max_body_rate: rad/s, roll/pitch/yaw rate magnitude.
        min_thrust_fraction: least thrust share, so the vehicle never free-falls.
    """

    max_thrust_accel: float = CRAZYFLIE_MAX_THRUST_ACCEL
    thrust_fraction: float = 0.6
    max_speed: float = 5.0
    max_tilt: float = np.radians(45.0)
    max_body_rate: float = 10.0
    min_thrust_fraction: float = 0.1

    def __post_init__(self) -> None:
        for f in ("max_thrust_accel", "max_speed", "max_tilt", "max_body_rate"):
            v = getattr(self, f)
            if not (np.isfinite(v) and v > 0):
                raise TrajoptError(f"limits.{f} must be a positive number, got {v}")
        if not 0 < self.thrust_fraction <= 1:
            raise TrajoptError(
                f"limits.thrust_fraction must be in (0, 1], got {self.thrust_fraction}"
            )
        if not 0 <= self.min_thrust_fraction < self.thrust_fraction:
            raise TrajoptError("limits.min_thrust_fraction must be in [0, thrust_fraction)")
        if self.thrust_fraction * self.max_thrust_accel <= GRAVITY:
            raise TrajoptError(
                f"limits: thrust_fraction {self.thrust_fraction} x {self.max_thrust_accel:.2f} m/s^2 cannot "
                f"even hold the weight ({GRAVITY} m/s^2): no trajectory can meet these limits"
            )
        if not self.max_tilt < np.pi / 2:
            raise TrajoptError("limits.max_tilt must be below 90 degrees")

    @property
    def thrust_accel(self) -> float:
        """Largest thrust per unit mass the trajectory may use, m/s^2."""
        return self.thrust_fraction * self.max_thrust_accel


@dataclass(frozen=True)
class LimitReport:
    """Peaks of a trajectory on dense samples, and whether they keep the limits."""

    peak_thrust_ratio: float  # of max_thrust_accel (not of the allowed fraction)
    min_thrust_ratio: float
    peak_speed: float
    peak_tilt: float
    peak_body_rate: float
    ok: bool
    violations: tuple[str, ...] = ()

    def as_dict(self) -> dict:
        return {
            "peak_thrust_ratio": self.peak_thrust_ratio,
            "min_thrust_ratio": self.min_thrust_ratio,
            "peak_speed": self.peak_speed,
            "peak_tilt_deg": float(np.degrees(self.peak_tilt)),
            "peak_body_rate": self.peak_body_rate,
            "within_limits": self.ok,
        }


def dense_times(
    traj: PiecewisePolynomial, per_segment: int = 64, rate: float = 500.0
) -> np.ndarray:
    """Sample times: ``per_segment`` per piece and at least ``rate`` Hz, breaks included."""
    parts = [
        np.linspace(a, b, max(per_segment, int((b - a) * rate) + 2))
        for a, b in zip(traj.breaks[:-1], traj.breaks[1:], strict=True)
    ]
    return np.unique(np.concatenate(parts))


def flatness_profile(traj: PiecewisePolynomial, t: np.ndarray) -> dict[str, np.ndarray]:
    """Thrust accel |f|, tilt, speed and body rate at the times t (each (N,))."""
    v, a, j = traj.evaluate(t, 1), traj.evaluate(t, 2), traj.evaluate(t, 3)
    f = a + np.array([0.0, 0.0, GRAVITY])
    fn = np.linalg.norm(f, axis=1)
    zb = f / fn[:, None]
    jperp = j - np.sum(j * zb, axis=1)[:, None] * zb
    rate = np.sqrt((np.linalg.norm(jperp, axis=1) / fn) ** 2 + np.asarray(traj.yaw(t, 1)) ** 2)
    return {
        "thrust": fn,
        "tilt": np.arccos(np.clip(zb[:, 2], -1, 1)),
        "speed": np.linalg.norm(v, axis=1),
        "rate": rate,
    }


def check_limits(traj: PiecewisePolynomial, limits: DynamicLimits) -> LimitReport:
    """Peaks on dense samples (64 a piece and 500 Hz at least) against ``limits``."""
    prof = flatness_profile(traj, dense_times(traj))
    fmax = limits.max_thrust_accel
    rep = {
        "thrust": prof["thrust"].max() / fmax,
        "min_thrust": prof["thrust"].min() / fmax,
        "speed": prof["speed"].max(),
        "tilt": prof["tilt"].max(),
        "rate": prof["rate"].max(),
    }
    bad = []
    if rep["thrust"] > limits.thrust_fraction:
        bad.append(f"thrust ratio {rep['thrust']:.3f} > {limits.thrust_fraction}")
    if rep["min_thrust"] < limits.min_thrust_fraction:
        bad.append(f"thrust ratio {rep['min_thrust']:.3f} < {limits.min_thrust_fraction}")
    if rep["speed"] > limits.max_speed:
        bad.append(f"speed {rep['speed']:.2f} m/s > {limits.max_speed}")
    if rep["tilt"] > limits.max_tilt:
        bad.append(f"tilt {np.degrees(rep['tilt']):.1f} deg > {np.degrees(limits.max_tilt):.1f}")
    if rep["rate"] > limits.max_body_rate:
        bad.append(f"body rate {rep['rate']:.2f} rad/s > {limits.max_body_rate}")
    return LimitReport(
        rep["thrust"],
        rep["min_thrust"],
        rep["speed"],
        rep["tilt"],
        rep["rate"],
        not bad,
        tuple(bad),
    )


def scale_time(traj: PiecewisePolynomial, factor: float) -> PiecewisePolynomial:
    """The same path flown ``factor`` times slower (factor > 1) or faster (< 1)."""
    if not (np.isfinite(factor) and factor > 0):
        raise TrajoptError(f"time scale factor must be positive, got {factor}")
    n = np.arange(traj.degree + 1)
    return PiecewisePolynomial(traj.breaks * factor, traj.coeffs / factor ** n[None, :, None])


def scale_to_limits(
    traj: PiecewisePolynomial,
    limits: DynamicLimits,
    tolerance: float = 1e-3,
    max_factor: float = 100.0,
) -> tuple[PiecewisePolynomial, float]:
    """Uniformly time-scale to the fastest version (within ``tolerance``) that keeps every limit.

    Returns:
        (scaled trajectory, factor) with ``check_limits(scaled, limits).ok`` guaranteed.

    Raises:
        TrajoptError: no factor up to ``max_factor`` meets the limits (the reason is named).
    """

    def ok(k: float) -> bool:
        return check_limits(scale_time(traj, k), limits).ok

    hi = 1.0
    while not ok(hi):
        hi *= 2.0
        if hi > max_factor:
            rep = check_limits(scale_time(traj, max_factor), limits)
            raise TrajoptError(
                f"no time scaling up to {max_factor}x meets the limits: {'; '.join(rep.violations)}"
            )
    lo = hi / 2.0
    while ok(lo) and lo > 1e-3:
        hi, lo = lo, lo / 2.0
    while hi - lo > tolerance * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if ok(mid) else (mid, hi)
    return scale_time(traj, hi), hi
