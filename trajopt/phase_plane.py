"""The time-optimal bound along a trajectory's path under the exact thrust ball (no toppra).

Along a path q(s) a flight s(t) has acceleration q'(s) s'' + q''(s) s'^2. With x = s'^2 and
u = s'' the thrust limit ||q' u + q'' x + g e_z|| <= F is, at each s, a ball constraint on
(u, x): the largest x for which some u is allowed is the maximum velocity curve, and for
each x the allowed u form an interval. The bound is TOPP-RA's two passes on a grid of s
(Pham and Pham, IEEE T-RO 2018): backward, the largest x from which the end can still be
reached at rest; forward, the greedy largest acceleration inside that set. It solves the
ball exactly where ``topp.time_optimal_bound`` (toppra) relaxes it to an outer polytope of
26 planes, so it is the tighter of the two (still a bound: no jerk limit, nothing left to a
controller).
"""

from __future__ import annotations

import math

import numpy as np
from quadlab.trajopt.errors import TrajoptError
from quadlab.trajopt.limits import GRAVITY
from quadlab.trajopt.trajectory import PiecewisePolynomial


def _u_range(a: tuple, b: tuple, x: float, f2: float) -> tuple[float, float]:
    """Interval of u with ||a u + b x + g e_z||^2 <= f2 (a, b 3-tuples); (nan, nan) if none."""
    w0, w1, w2 = b[0] * x, b[1] * x, b[2] * x + GRAVITY
    aa = a[0] * a[0] + a[1] * a[1] + a[2] * a[2]
    ww = w0 * w0 + w1 * w1 + w2 * w2
    if aa < 1e-18:  # at rest on the path: u is free while the thrust allows x
        return (-math.inf, math.inf) if ww <= f2 else (math.nan, math.nan)
    aw = a[0] * w0 + a[1] * w1 + a[2] * w2
    disc = aw * aw - aa * (ww - f2)
    if disc < -1e-9 * (aw * aw + aa * ww):  # rounding at the maximum velocity curve is kept
        return math.nan, math.nan
    r = math.sqrt(max(disc, 0.0))
    return (-aw - r) / aa, (-aw + r) / aa


def max_velocity_curve(dq: np.ndarray, ddq: np.ndarray, thrust_accel: float) -> np.ndarray:
    """(N,) largest x = s'^2 at which some s'' keeps ||q' s'' + q'' x + g e_z|| <= F.

    Args:
        dq, ddq: (N, 3) path derivatives q'(s), q''(s) (m per unit s, per unit s^2).
        thrust_accel: F, m/s^2 (> g).
    """
    g = np.array([0.0, 0.0, GRAVITY])
    n = np.linalg.norm(dq, axis=1)
    unit = np.where(n[:, None] > 1e-9, dq / np.maximum(n, 1e-300)[:, None], 0.0)
    # the part of q'' x + g that q' s'' cannot cancel
    b = ddq - np.sum(ddq * unit, axis=1)[:, None] * unit
    c = g - np.sum(g * unit, axis=1)[:, None] * unit
    bb = np.sum(b * b, axis=1)
    bc = np.sum(b * c, axis=1)
    cc = np.sum(c * c, axis=1)
    disc = np.maximum(bc**2 - bb * (cc - thrust_accel**2), 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        x = np.where(bb > 1e-18, (-bc + np.sqrt(disc)) / bb, np.inf)
    return x


def arc_length_derivatives(
    traj: PiecewisePolynomial, gridpoints: int, oversample: int = 8
) -> tuple[np.ndarray, np.ndarray, float]:
    """(q'(s) (N, 3) unit tangents, q''(s) (N, 3) curvature vectors in 1/m, ds m) on N
    points evenly spaced in arc length s along ``traj``'s path. At the rest points at its
    ends the tangent and curvature of the nearest inner point are used."""
    tau = np.linspace(0.0, traj.duration, oversample * gridpoints)
    length = np.concatenate(
        [[0.0], np.cumsum(np.linalg.norm(np.diff(traj.evaluate(tau), axis=0), axis=1))]
    )
    if length[-1] <= 1e-9:
        raise TrajoptError("the path has no length: nothing to bound")
    s = np.linspace(0.0, length[-1], gridpoints)
    t = np.interp(s, length, tau)
    t[0], t[-1] = t[1], t[-2]
    v, a = traj.evaluate(t, 1), traj.evaluate(t, 2)
    speed = np.linalg.norm(v, axis=1)
    moving = speed > 1e-9 * max(1.0, speed.max())
    if not moving.any():
        raise TrajoptError("the trajectory does not move: nothing to bound")
    # where it stops for an instant inside the path, the nearest moving point's values
    idx = np.where(moving, np.arange(len(t)), 0)
    idx = np.maximum.accumulate(idx)
    idx = np.where(moving[idx], idx, np.argmax(moving))
    v, a, speed = v[idx], a[idx], speed[idx]
    unit = v / speed[:, None]
    curv = (a - np.sum(a * unit, axis=1)[:, None] * unit) / speed[:, None] ** 2
    return unit, curv, float(s[1] - s[0])


def phase_plane_bound(
    traj: PiecewisePolynomial, thrust_accel: float, gridpoints: int = 2000
) -> float:
    """Least time (s) to fly ``traj``'s path from rest to rest with ||a + g e_z|| <= F.

    Args:
        traj: the trajectory whose geometric path is used (re-parametrised by arc length).
        thrust_accel: F, thrust limit per unit mass, m/s^2 (> g).
        gridpoints: points of the arc-length grid (>= 10).

    Raises:
        TrajoptError: F cannot hold the weight, or the path cannot be flown under it.
    """
    if not thrust_accel > GRAVITY:
        raise TrajoptError(f"thrust limit {thrust_accel} m/s^2 cannot hold the weight")
    if gridpoints < 10:
        raise TrajoptError(f"gridpoints must be >= 10, got {gridpoints}")
    dq, ddq, ds = arc_length_derivatives(traj, gridpoints)
    mvc = max_velocity_curve(dq, ddq, thrust_accel).tolist()
    a = [tuple(r) for r in dq.tolist()]
    b = [tuple(r) for r in ddq.tolist()]
    f2 = thrust_accel**2
    n = gridpoints - 1
    # backward: the largest x at each s from which braking reaches the end at rest
    reach = [0.0] * gridpoints
    for i in range(n - 1, -1, -1):
        lo, _ = _u_range(a[i + 1], b[i + 1], reach[i + 1], f2)
        if math.isnan(lo):
            raise TrajoptError(
                f"the path cannot be flown under {thrust_accel:g} m/s^2 {i * ds:.3f} m along it"
            )
        reach[i] = min(mvc[i], max(0.0, reach[i + 1] - 2.0 * ds * max(lo, -1e12)))
    # forward: accelerate as hard as allowed without leaving the reachable set
    x = [0.0] * gridpoints
    for i in range(n):
        _, hi = _u_range(a[i], b[i], x[i], f2)
        x[i + 1] = min(reach[i + 1], x[i] + 2.0 * ds * (hi if not math.isnan(hi) else 0.0))
    root = np.sqrt(np.maximum(x, 0.0))
    pair = root[1:] + root[:-1]
    if np.any(pair <= 0.0):
        raise TrajoptError("the path cannot be flown under the thrust limit (stalls on it)")
    return float(np.sum(2.0 * ds / pair))
