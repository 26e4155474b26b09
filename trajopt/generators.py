"""Trajectory generators: the report's constant-velocity trajectory and minimum snap."""

from __future__ import annotations

import numpy as np
from quadlab.trajopt.errors import TrajoptError
from quadlab.trajopt.qp.problem import MinDerivativeProblem
from quadlab.trajopt.qp.solve import solve
from quadlab.trajopt.trajectory import PiecewisePolynomial


def _points(name: str, path: object) -> np.ndarray:
    p = np.asarray(path, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) < 2:
        raise TrajoptError(f"{name}: expected shape (N, 3) with N >= 2, got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise TrajoptError(f"{name}: coordinates must be finite")
    return p


def drop_repeated_points(path: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """(N', 3) the path without consecutive points closer than ``tol`` m."""
    keep = np.ones(len(path), dtype=bool)
    keep[1:] = np.linalg.norm(np.diff(path, axis=0), axis=1) > tol
    out = path[keep]
    if len(out) < 2:
        raise TrajoptError("the path has no two distinct points")
    return out


def distance_over_speed(waypoints: np.ndarray, speed: float) -> np.ndarray:
    """(M,) segment times, s: the report's allocation, distance / speed (eq. 18)."""
    if not (np.isfinite(speed) and speed > 0):
        raise TrajoptError(f"speed must be a positive number of m/s, got {speed}")
    return np.linalg.norm(np.diff(waypoints, axis=0), axis=1) / speed


def constant_velocity(path: np.ndarray, speed: float = 1.0) -> PiecewisePolynomial:
    """The lab report's trajectory: straight segments flown at constant speed.

    The dense path's points are the waypoints; segment time = distance / speed; position
    is linear in time with velocity = speed x unit direction; higher derivatives are zero.

    Args:
        path: (N, 3) points, m (repeated consecutive points are dropped).
        speed: m/s (the report flew 1.0).
    """
    w = drop_repeated_points(_points("path", path))
    durations = distance_over_speed(w, speed)
    coeffs = np.zeros((len(durations), 2, 4))
    coeffs[:, 0, :3] = w[:-1]
    coeffs[:, 1, :3] = np.diff(w, axis=0) / durations[:, None]
    return PiecewisePolynomial(np.concatenate([[0.0], np.cumsum(durations)]), coeffs)


def min_snap(
    waypoints: np.ndarray,
    durations: np.ndarray | None = None,
    *,
    speed: float = 1.0,
    start_derivatives: np.ndarray | None = None,
    end_derivatives: np.ndarray | None = None,
    backend: str | None = None,
    order: int = 4,
) -> PiecewisePolynomial:
    """Minimum-snap trajectory (Mellinger & Kumar, ICRA 2011) through the waypoints.

    Args:
        waypoints: (M + 1, 3) points, m.
        durations: (M,) segment times, s; default distance / speed.
        speed: m/s, used when ``durations`` is None.
        start_derivatives, end_derivatives: (3, 3) velocity, acceleration and jerk at the
            ends (default: rest to rest).
        backend: QP backend (default: the closed form).
        order: 4 for snap; 2 and 3 give minimum acceleration and jerk.
    """
    w = _points("waypoints", waypoints)
    if durations is None:
        w = drop_repeated_points(w)
        durations = distance_over_speed(w, speed)
    prob = MinDerivativeProblem(w, durations, order, start_derivatives, end_derivatives)
    return solve(prob, backend).trajectory
