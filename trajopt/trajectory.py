"""The trajectory type: a piecewise polynomial in 3-D plus yaw, called with (t, order)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from quadlab.trajopt.basis import falling
from quadlab.trajopt.errors import TrajoptError


@dataclass(frozen=True)
class FlatOutputs:
    """Flat outputs at one time (the RotorPy / flightsim set, SI units).

    Attributes:
        x, x_dot, x_ddot, x_dddot, x_ddddot: (3,) position (m) and its derivatives
            (m/s, m/s^2, m/s^3, m/s^4).
        yaw: heading, rad. yaw_dot: its rate, rad/s.
    """

    x: np.ndarray
    x_dot: np.ndarray
    x_ddot: np.ndarray
    x_dddot: np.ndarray
    x_ddddot: np.ndarray
    yaw: float
    yaw_dot: float


@dataclass(frozen=True)
class Samples:
    """A trajectory sampled on a time grid: t (N,), position..snap (N, 3), yaw, yaw_rate (N,)."""

    t: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    acc: np.ndarray
    jerk: np.ndarray
    snap: np.ndarray
    yaw: np.ndarray
    yaw_rate: np.ndarray


@dataclass(frozen=True, eq=False)
class PiecewisePolynomial:
    """A piecewise-polynomial trajectory in x, y, z and yaw.

    Attributes:
        breaks: (S + 1,) segment boundaries in s, ascending, starting at 0.
        coeffs: (S, D + 1, 4) coefficients of each segment in ascending powers of the time
            since the segment's start; the last axis is x, y, z (m) and yaw (rad).

    Before 0 and after the end the trajectory holds its end positions (and yaw) with all
    derivatives zero.
    """

    breaks: np.ndarray
    coeffs: np.ndarray

    def __post_init__(self) -> None:
        b = np.asarray(self.breaks, dtype=float)
        c = np.asarray(self.coeffs, dtype=float)
        if b.ndim != 1 or len(b) < 2:
            raise TrajoptError(f"breaks: expected shape (S + 1,) with S >= 1, got {b.shape}")
        if c.ndim != 3 or c.shape[0] != len(b) - 1 or c.shape[2] != 4:
            raise TrajoptError(f"coeffs: expected shape ({len(b) - 1}, D + 1, 4), got {c.shape}")
        if not (np.all(np.isfinite(b)) and np.all(np.isfinite(c))):
            raise TrajoptError("breaks and coeffs must be finite")
        if b[0] != 0.0 or np.any(np.diff(b) <= 0):
            raise TrajoptError("breaks must start at 0 and increase strictly")
        b.flags.writeable = False
        c.flags.writeable = False
        object.__setattr__(self, "breaks", b)
        object.__setattr__(self, "coeffs", c)
        object.__setattr__(self, "_dcache", {})

    @classmethod
    def trusted(cls, breaks: np.ndarray, coeffs: np.ndarray) -> PiecewisePolynomial:
        """Construct from arrays quadlab itself computed (float64, right shapes, finite),
        skipping the checks; public input goes through the normal constructor."""
        obj = object.__new__(cls)
        breaks.setflags(write=False)
        coeffs.setflags(write=False)
        vars(obj).update(breaks=breaks, coeffs=coeffs, _dcache={})  # frozen: no __setattr__
        return obj

    # ----------------------------------------------------------------- shape
    @property
    def duration(self) -> float:
        """Total duration, s."""
        return float(self.breaks[-1])

    @property
    def durations(self) -> np.ndarray:
        """(S,) segment durations, s."""
        return np.diff(self.breaks)

    @property
    def joins(self) -> np.ndarray:
        """(S - 1, 3) positions where consecutive segments meet, m."""
        return np.asarray(self.evaluate(self.breaks[1:-1]))[:, :3]

    @property
    def num_segments(self) -> int:
        """Number of polynomial pieces S."""
        return self.coeffs.shape[0]

    @property
    def degree(self) -> int:
        """Polynomial degree D."""
        return self.coeffs.shape[1] - 1

    def translated(self, offset: np.ndarray) -> PiecewisePolynomial:
        """The same trajectory moved by ``offset`` (3,) m (yaw unchanged): what the
        firmware's high-level commander flies for a trajectory started with
        ``relative=True``, the pieces shifted to begin where the vehicle is."""
        d = np.asarray(offset, dtype=float)
        if d.shape != (3,) or not np.all(np.isfinite(d)):
            raise TrajoptError(f"offset: expected 3 finite numbers (m), got {d.tolist()}")
        c = np.array(self.coeffs)
        c[:, 0, :3] += d
        return PiecewisePolynomial(self.breaks, c)

    def _derivative_coeffs(self, order: int) -> np.ndarray:
        cache = self._dcache  # type: ignore[attr-defined]
        if order not in cache:
            d = self.degree
            if order > d:
                cache[order] = np.zeros((self.num_segments, 1, 4))
            else:
                f = np.array([falling(n + order, order) for n in range(d + 1 - order)])
                cache[order] = self.coeffs[:, order:, :] * f[None, :, None]
        return cache[order]

    def _eval_all(self, t: np.ndarray, order: int) -> np.ndarray:
        """(N, 4) values of x, y, z, yaw derivatives of ``order`` at the times t."""
        if order < 0:
            raise TrajoptError(f"order must be >= 0, got {order}")
        tc = np.clip(t, 0.0, self.duration)
        seg = np.clip(np.searchsorted(self.breaks, tc, side="right") - 1, 0, self.num_segments - 1)
        tau = tc - self.breaks[seg]
        dc = self._derivative_coeffs(order)[seg]  # (N, n, 4)
        out = dc[:, -1, :].copy()
        for n in range(dc.shape[1] - 2, -1, -1):
            out = out * tau[:, None] + dc[:, n, :]
        if order > 0:
            out[(t < 0.0) | (t > self.duration)] = 0.0
        return out

    def flat_rows(self, t: np.ndarray) -> np.ndarray:
        """(N, 17) rows of the flat outputs at the times t (N,) s: position, velocity,
        acceleration, jerk, snap (3 each), yaw, yaw rate (the simulator's reference rows;
        compiled: ``_trajectory_kernel``, the same values as ``evaluate`` and ``yaw``)."""
        from quadlab.trajopt._trajectory_kernel import flat_rows_kernel

        ta = np.asarray(t, dtype=float)
        if ta.ndim != 1 or not np.all(np.isfinite(ta)):
            raise TrajoptError("t must be an (N,) array of finite times")
        rows = np.empty((len(ta), 17))
        d = [np.ascontiguousarray(self._derivative_coeffs(k)) for k in range(5)]
        flat_rows_kernel(np.asarray(self.breaks, dtype=float), float(self.duration), *d, ta, rows)
        return rows

    # ----------------------------------------------------------------- evaluation
    def __call__(self, t: float | np.ndarray, order: int = 0) -> np.ndarray:
        """Same as :meth:`evaluate`."""
        return self.evaluate(t, order)

    def evaluate(self, t: float | np.ndarray, order: int = 0) -> np.ndarray:
        """Position (order 0) or its ``order``-th time derivative.

        Args:
            t: a time (s) or an (N,) array of times.
            order: 0 position (m), 1 velocity, 2 acceleration, 3 jerk, 4 snap, ...

        Returns:
            (3,) for a scalar t, (N, 3) for an array.
        """
        ta = np.asarray(t, dtype=float)
        if not np.all(np.isfinite(ta)):
            raise TrajoptError("t must be finite")
        out = self._eval_all(np.atleast_1d(ta), int(order))[:, :3]
        return out[0] if ta.ndim == 0 else out

    def yaw(self, t: float | np.ndarray, order: int = 0) -> float | np.ndarray:
        """Yaw (rad) or its ``order``-th derivative at t: a float, or (N,) for an array."""
        ta = np.asarray(t, dtype=float)
        out = self._eval_all(np.atleast_1d(ta), int(order))[:, 3]
        return float(out[0]) if ta.ndim == 0 else out

    def flat_outputs(self, t: float) -> FlatOutputs:
        """The flat outputs at one time t (s)."""
        tt = np.array([float(t)])
        v = [self._eval_all(tt, k)[0] for k in range(5)]
        return FlatOutputs(
            v[0][:3], v[1][:3], v[2][:3], v[3][:3], v[4][:3], float(v[0][3]), float(v[1][3])
        )

    def sample(self, rate: float = 100.0) -> Samples:
        """Uniform samples at ``rate`` Hz from 0 through the end (the last sample is at or
        past the end; one more rest sample is added if the end is not at rest)."""
        if not (np.isfinite(rate) and rate > 0):
            raise TrajoptError(f"rate must be positive, got {rate}")
        n = int(np.ceil(self.duration * rate - 1e-9))
        t = np.arange(n + 1) / rate
        end_vel = self._eval_all(np.array([self.duration]), 1)[0]
        if np.linalg.norm(end_vel) > 1e-9 and t[-1] <= self.duration:
            t = np.append(t, (n + 1) / rate)
        v = [self._eval_all(t, k) for k in range(5)]
        return Samples(
            t,
            v[0][:, :3],
            v[1][:, :3],
            v[2][:, :3],
            v[3][:, :3],
            v[4][:, :3],
            v[0][:, 3],
            v[1][:, 3],
        )

    def max_speed(self, rate: float = 1000.0) -> float:
        """Largest speed (m/s) on a dense grid of ``rate`` Hz plus every break."""
        t = np.union1d(np.linspace(0, self.duration, int(self.duration * rate) + 2), self.breaks)
        return float(np.linalg.norm(self.evaluate(t, 1), axis=1).max())

    def __repr__(self) -> str:
        return f"PiecewisePolynomial({self.num_segments} segments, degree {self.degree}, {self.duration:.3f} s)"
