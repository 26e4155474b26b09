"""Non-uniform retiming: the same geometry flown at a speed that varies along it.

A speed profile k(tau) > 0 over the original time tau in [0, T] gives the new time
t(tau) = integral_0^tau ds / k(s) (k < 1 slower, k > 1 faster). The retimed trajectory is the
rest-to-rest minimum snap through the original positions at knots every ``knot_spacing``
seconds of tau (and at most MAX_GAP spacings apart in t), reached at the new times t(tau_k):
a polynomial again, pinned to the old geometry at every knot (the caller re-checks the
margin between them).
"""

from __future__ import annotations

import numpy as np
from quadlab.trajopt.errors import TrajoptError
from quadlab.trajopt.qp.problem import MinDerivativeProblem
from quadlab.trajopt.qp.solve import solve
from quadlab.trajopt.trajectory import PiecewisePolynomial

MAX_GAP = 4.0
"""Largest new-time gap between knots, in knot spacings."""


def retime_map(grid: np.ndarray, speed: np.ndarray) -> np.ndarray:
    """(G,) new times t(grid) for the speed factors ``speed`` (G,) on the (G,) tau grid, s
    (trapezoidal integral of 1 / speed)."""
    grid = np.asarray(grid, dtype=float)
    speed = np.asarray(speed, dtype=float)
    if grid.ndim != 1 or speed.shape != grid.shape or len(grid) < 2:
        raise TrajoptError(
            f"grid and speed: expected equal (G >= 2,) shapes, got {grid.shape}, {speed.shape}"
        )
    if not (np.all(np.isfinite(speed)) and np.all(speed > 0)):
        raise TrajoptError("speed factors must be finite and > 0")
    if np.any(np.diff(grid) <= 0):
        raise TrajoptError("grid: times must increase")
    inv = 1.0 / speed
    return np.concatenate([[0.0], np.cumsum(0.5 * (inv[1:] + inv[:-1]) * np.diff(grid))]) + grid[0]


def retime(
    trajectory: PiecewisePolynomial,
    grid: np.ndarray,
    speed: np.ndarray,
    knot_spacing: float = 0.15,
) -> PiecewisePolynomial:
    """``trajectory`` flown with speed factors ``speed`` (G,) given on the tau ``grid`` (G,),
    which must span [0, duration]; positions are pinned every ``knot_spacing`` s of tau."""
    if not (np.isfinite(knot_spacing) and knot_spacing > 0):
        raise TrajoptError(f"knot_spacing must be > 0 s, got {knot_spacing}")
    T = trajectory.duration
    if abs(grid[0]) > 1e-9 or abs(grid[-1] - T) > 1e-9:
        raise TrajoptError(f"grid must span [0, {T:g}] s, got [{grid[0]:g}, {grid[-1]:g}]")
    t_new = retime_map(grid, speed)
    knots = np.linspace(0.0, T, max(2, int(np.ceil(T / knot_spacing))) + 1)
    times = np.interp(knots, grid, t_new)
    # a stretch slowed a lot would leave knots far apart in the new time, and the polynomial
    # between them free to wander off the geometry: split such gaps (at most MAX_GAP knot
    # spacings of new time each)
    parts = np.maximum(1, np.ceil(np.diff(times) / (MAX_GAP * knot_spacing))).astype(int)
    if parts.max() > 1:
        times = np.concatenate(
            [
                np.linspace(a, b, k, endpoint=False)
                for a, b, k in zip(times[:-1], times[1:], parts, strict=True)
            ]
            + [times[-1:]]
        )
        knots = np.interp(times, t_new, grid)  # evenly spaced in the new time
    return solve(MinDerivativeProblem(trajectory.evaluate(knots), np.diff(times), 4)).trajectory
