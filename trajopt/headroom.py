"""Headroom retiming: fly faster wherever a uniformly scaled trajectory is below its limits.

``limits.scale_to_limits`` slows a whole trajectory until its single worst sample meets a
limit; everywhere else thrust, tilt and speed are left unused. Flying the neighbourhood of
time tau k times faster multiplies velocity by k and (for a slowly varying k) acceleration
by k^2, so each sample has a largest factor ``local_speed_factor`` at which it would still
keep the thrust, tilt and speed limits. That factor, capped, made smooth (the least value
over ``window`` seconds, then their mean over ``window`` seconds, so the speed changes on the
time scale of a controller's response, not of a sample) and applied with ``trajopt.retime``
to the same geometry, gives a faster trajectory; a final uniform scaling puts the
transitions (whose dk/dtau terms add acceleration, and whose jerk sets the body rates) back
within every limit. It is time-optimal path parameterisation's idea (toppra's bound rides
the limit everywhere) kept smooth enough for a controller to follow.
"""

from __future__ import annotations

import numpy as np
from quadlab.trajopt.errors import TrajoptError
from quadlab.trajopt.limits import GRAVITY, DynamicLimits, scale_to_limits
from quadlab.trajopt.retime import retime
from quadlab.trajopt.trajectory import PiecewisePolynomial
from scipy.ndimage import minimum_filter1d, uniform_filter1d

GRID_STEP = 0.01
"""s between the samples of the speed factor."""
REST = 1e-9
"""Speeds (m/s) and accelerations (m/s^2) below this count as none."""


def local_speed_factor(
    velocity: np.ndarray, acceleration: np.ndarray, limits: DynamicLimits
) -> np.ndarray:
    """(N,) largest k per sample such that velocity k v and acceleration k^2 a keep the
    thrust (both bounds), tilt and speed ``limits``; inf where nothing binds (at rest).

    Args:
        velocity: (N, 3) m/s. acceleration: (N, 3) m/s^2.
    """
    v = np.asarray(velocity, dtype=float)
    a = np.asarray(acceleration, dtype=float)
    if v.ndim != 2 or v.shape[1] != 3 or a.shape != v.shape:
        raise TrajoptError(
            f"velocity and acceleration: expected equal (N, 3) shapes, got {v.shape}, {a.shape}"
        )
    # below REST (m/s, m/s^2) a sample counts as at rest: no factor follows from it
    a = np.where(np.linalg.norm(a, axis=1, keepdims=True) < REST, 0.0, a)
    v = np.where(np.linalg.norm(v, axis=1, keepdims=True) < REST, 0.0, v)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        # u = k^2; thrust |u a + g e_z|^2 = aa u^2 + 2 ag u + g^2 <= hi^2: the positive
        # root in the form without cancellation
        aa = np.einsum("ij,ij->i", a, a)
        ag = a[:, 2] * GRAVITY
        room = limits.thrust_accel**2 - GRAVITY**2  # > 0
        den = ag + np.sqrt(ag**2 + aa * room)
        u = np.where(den > 0, room / den, np.inf)
        # ... and >= lo^2: a falling reference (ag < 0) may dip below it at the smaller root
        lo = limits.min_thrust_fraction * limits.max_thrust_accel
        disc_lo = ag**2 - aa * (GRAVITY**2 - lo**2)
        dips = (ag < 0) & (disc_lo >= 0)
        u_lo = (GRAVITY**2 - lo**2) / (-ag + np.sqrt(np.maximum(disc_lo, 0.0)))
        u = np.where(dips, np.minimum(u, u_lo), u)
        # tilt: |a_h| u <= tan(max_tilt) (g + a_z u)
        tan = np.tan(limits.max_tilt)
        coef = np.hypot(a[:, 0], a[:, 1]) - tan * a[:, 2]
        u = np.where(coef > 0, np.minimum(u, tan * GRAVITY / coef), u)
        vv = np.einsum("ij,ij->i", v, v)
        u = np.where(vv > 0, np.minimum(u, limits.max_speed**2 / vv), u)
    return np.sqrt(u)


def use_headroom(
    trajectory: PiecewisePolynomial,
    limits: DynamicLimits,
    *,
    window: float = 1.0,
    max_factor: float = 2.0,
    knot_spacing: float = 0.15,
) -> PiecewisePolynomial:
    """``trajectory``'s geometry flown faster where its limits leave room (see the module doc).

    Args:
        trajectory: a trajectory within ``limits`` (e.g. ``scale_to_limits``'s).
        limits: DynamicLimits; the result keeps them (``check_limits(...).ok``).
        window: s of reference time over which the speed factor is smoothed (> 0).
        max_factor: largest speed-up anywhere (>= 1).
        knot_spacing: s between the positions the retimed polynomial is pinned to.

    Returns:
        The retimed PiecewisePolynomial (pinned to the input's positions every
        ``knot_spacing`` s; callers re-check the margin between them), never slower than
        needed to keep the limits.
    """
    if not (np.isfinite(window) and window > 0):
        raise TrajoptError(f"window must be > 0 s, got {window}")
    if not (np.isfinite(max_factor) and max_factor >= 1):
        raise TrajoptError(f"max_factor must be >= 1, got {max_factor}")
    T = trajectory.duration
    grid = np.linspace(0.0, T, max(2, int(np.ceil(T / GRID_STEP))) + 1)
    k = local_speed_factor(trajectory.evaluate(grid, 1), trajectory.evaluate(grid, 2), limits)
    k = np.clip(k, 1.0, max_factor)
    n = max(1, round(window / GRID_STEP))
    k = uniform_filter1d(minimum_filter1d(k, n, mode="nearest"), n, mode="nearest")
    faster = retime(trajectory, grid, k, knot_spacing)
    return scale_to_limits(faster, limits)[0]
