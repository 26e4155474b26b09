"""Segment times: the report's distance / speed, a trapezoidal profile, and optimised times.

Optimised times minimise ``sum(T) + rho * J(T)``, with J the minimum-snap cost of the
closed form at times T. Its gradient is analytic: by the envelope theorem
dJ/dT_i = e_i^T (dH_i/dT_i) e_i, where e_i are segment i's optimal endpoint derivatives and
H_i(T) its cost Hessian in them (entries scale as T^(1 - 2r + k_a + k_b)). The weight rho is
dimensionless times ``sum(T0) / J(T0)`` so the two terms start level; a uniform time
scaling to the dynamic limits (``limits.scale_to_limits``) then sets the overall pace.
"""

from __future__ import annotations

import numpy as np
from quadlab.trajopt.basis import endpoint_hessian, falling
from quadlab.trajopt.errors import TrajoptError
from quadlab.trajopt.limits import GRAVITY, DynamicLimits
from quadlab.trajopt.qp.problem import MinDerivativeProblem
from quadlab.trajopt.qp.solve import solve
from quadlab.trajopt.trajectory import PiecewisePolynomial
from scipy.optimize import minimize


def trapezoidal_times(waypoints: np.ndarray, max_speed: float, max_accel: float) -> np.ndarray:
    """(M,) times to fly each segment rest-to-rest with a trapezoidal (or triangular) speed
    profile under ``max_speed`` (m/s) and ``max_accel`` (m/s^2)."""
    if not (max_speed > 0 and max_accel > 0):
        raise TrajoptError(
            f"max_speed and max_accel must be positive, got {max_speed}, {max_accel}"
        )
    d = np.linalg.norm(np.diff(np.asarray(waypoints, float), axis=0), axis=1)
    d_ramp = max_speed**2 / max_accel  # distance to accelerate and brake
    return np.where(
        d >= d_ramp, d / max_speed + max_speed / max_accel, 2.0 * np.sqrt(d / max_accel)
    )


def trapezoidal_times_within(waypoints: np.ndarray, limits: DynamicLimits) -> np.ndarray:
    """``trapezoidal_times`` at the limits' speed and the horizontal acceleration their
    thrust leaves beside the weight, sqrt(thrust_accel^2 - g^2) (m/s^2)."""
    a_max = np.sqrt(max(limits.thrust_accel**2 - GRAVITY**2, 1e-6))
    return trapezoidal_times(waypoints, limits.max_speed, a_max)


def endpoint_derivatives(traj: PiecewisePolynomial, r: int) -> np.ndarray:
    """(M, 2r, 3) derivatives of orders 0..r-1 at each segment's start, then its end."""
    c = traj.coeffs[:, :, :3]
    d = traj.degree
    T = traj.durations
    out = np.zeros((traj.num_segments, 2 * r, 3))
    for k in range(r):
        f = np.array([falling(n, k) for n in range(d + 1)])
        out[:, k] = c[:, k] * f[k]
        powers = T[:, None] ** np.clip(np.arange(d + 1) - k, 0, None)[None, :]
        out[:, r + k] = np.einsum("mn,mna->ma", f[None, :] * powers * (np.arange(d + 1) >= k), c)
    return out


def snap_cost_and_gradient(
    waypoints: np.ndarray, times: np.ndarray, r: int = 4
) -> tuple[float, np.ndarray, PiecewisePolynomial]:
    """(J, dJ/dT (M,), trajectory) of the rest-to-rest minimum-derivative problem."""
    sol = solve(MinDerivativeProblem(waypoints, times, r))
    e = endpoint_derivatives(sol.trajectory, r)
    hd = np.asarray(endpoint_hessian(r))
    k = np.concatenate([np.arange(r), np.arange(r)])
    expo = 1 - 2 * r + k[:, None] + k[None, :]  # (2r, 2r)
    T = np.asarray(times, float)
    dh = hd[None] * expo[None] * T[:, None, None] ** (expo[None] - 1)
    grad = np.einsum("mpa,mpq,mqa->m", e, dh, e)
    return sol.cost, grad, sol.trajectory


def optimize_times(
    waypoints: np.ndarray, initial: np.ndarray, weight: float = 1.0, r: int = 4, max_iter: int = 200
) -> np.ndarray:
    """(M,) segment times minimising sum(T) + rho J(T) from ``initial`` (see the module doc)."""
    t0 = np.asarray(initial, dtype=float)
    if t0.ndim != 1 or len(t0) != len(waypoints) - 1 or np.any(t0 <= 0):
        raise TrajoptError(
            f"initial times: expected ({len(waypoints) - 1},) positive values, got {t0}"
        )
    if not (np.isfinite(weight) and weight > 0):
        raise TrajoptError(f"weight must be positive, got {weight}")
    j0, _, _ = snap_cost_and_gradient(waypoints, t0, r)
    rho = weight * t0.sum() / max(j0, 1e-12)

    def f(x: np.ndarray) -> tuple[float, np.ndarray]:
        T = np.exp(x)
        j, g, _ = snap_cost_and_gradient(waypoints, T, r)
        return T.sum() + rho * j, (1.0 + rho * g) * T

    x0 = np.log(t0)
    res = minimize(
        f,
        x0,
        jac=True,
        method="L-BFGS-B",
        bounds=[(xi - 3.0, xi + 3.0) for xi in x0],
        options={"maxiter": max_iter},
    )
    if not np.all(np.isfinite(res.x)):
        raise TrajoptError(f"segment-time optimisation did not converge: {res.message}")
    return np.exp(res.x)
