"""The point-mass problem (``point_mass``) solved by IPOPT through casadi (exact first and
second derivatives), started from a trajectory through the corridor (the corridor
optimiser's) or from its joins at bang-bang times; the result is
re-checked on its own (box hulls of every step, thrust of every acceleration, the dynamics,
rest at both ends) and one that breaks a constraint by more than 1e-6 raises SolverError."""

from __future__ import annotations

import time

import numpy as np
from quadlab.trajopt.corridor import box_overlaps
from quadlab.trajopt.errors import SolverError
from quadlab.trajopt.limits import GRAVITY
from quadlab.trajopt.spatiotemporal.point_mass import PointMassProblem, PointMassSolution
from quadlab.trajopt.trajectory import PiecewisePolynomial

TOLERANCE = 1e-6
"""m, m/s^2: how far the re-check lets a constraint be broken (IPOPT's tolerance is 1e-8)."""


def _initial(problem: PointMassProblem, joins: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """(positions (S * N + 1, 3) along start, joins, goal; durations (S,))."""
    b = problem.boxes
    S, N = len(b), problem.intervals
    if joins is None:
        lo, hi = box_overlaps(b)
        joins = 0.5 * (lo + hi)
    wps = np.vstack([problem.start, np.reshape(joins, (-1, 3)), problem.goal])
    a = np.sqrt(problem.thrust_accel**2 - GRAVITY**2)
    dist = np.linalg.norm(np.diff(wps, axis=0), axis=1)
    T = np.maximum(2.0 * np.sqrt(np.maximum(dist, 1e-3) / a), 0.05)
    s = np.linspace(0.0, 1.0, N + 1)[:-1]
    pts = [wps[i] + (wps[i + 1] - wps[i]) * u for i in range(S) for u in s]
    return np.vstack([*pts, wps[-1]]), T


def _from_trajectory(
    problem: PointMassProblem, trajectory: PiecewisePolynomial
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(positions, velocities, accelerations, durations) sampled from a trajectory with one
    piece per box (e.g. the corridor optimiser's, feasible for the point mass too)."""
    N = problem.intervals
    T = np.asarray(trajectory.durations, dtype=float)
    t = np.concatenate(
        [trajectory.breaks[i] + T[i] * np.arange(N) / N for i in range(len(T))]
        + [[trajectory.duration]]
    )
    P = np.asarray(trajectory.evaluate(t))[:, :3]
    V = np.asarray(trajectory.evaluate(t, 1))[:, :3]
    h = np.repeat(T / N, N)[:, None]
    return P, V, np.diff(V, axis=0) / h, T


def solve_point_mass(
    problem: PointMassProblem,
    *,
    joins: np.ndarray | None = None,
    start_from: PiecewisePolynomial | None = None,
    max_iterations: int = 3000,
) -> PointMassSolution:
    """Solve ``problem`` (see ``point_mass``).

    Args:
        joins: (S - 1, 3) points in consecutive boxes' overlaps to start from (None: their
            centres).
        start_from: a trajectory with one piece per box to start from instead (the
            corridor optimiser's: inside the boxes and the thrust ball, so IPOPT starts
            feasible but for the discretisation).
        max_iterations: IPOPT's.

    Raises:
        SolverError: IPOPT did not converge, or the result breaks a constraint.
    """
    import casadi as ca

    t0 = time.perf_counter()
    b = problem.boxes
    S, N = len(b), problem.intervals
    K = S * N
    opti = ca.Opti()
    P = opti.variable(K + 1, 3)
    V = opti.variable(K + 1, 3)
    A = opti.variable(K, 3)
    T = opti.variable(S)
    opti.minimize(ca.sum1(T))
    opti.subject_to(P[0, :] == ca.DM(problem.start).T)
    opti.subject_to(P[K, :] == ca.DM(problem.goal).T)
    opti.subject_to(V[0, :] == 0)
    opti.subject_to(V[K, :] == 0)
    opti.subject_to(opti.bounded(1e-3, T, 60.0))
    f2 = problem.thrust_accel**2
    for i in range(S):
        h = T[i] / N
        ks = slice(i * N, (i + 1) * N)
        k1 = slice(i * N + 1, (i + 1) * N + 1)
        opti.subject_to(P[k1, :] == P[ks, :] + h * V[ks, :] + 0.5 * h**2 * A[ks, :])
        opti.subject_to(V[k1, :] == V[ks, :] + h * A[ks, :])
        mid = P[ks, :] + 0.5 * h * V[ks, :]
        for pts in (P[ks, :], mid, P[k1, :]):
            for ax in range(3):
                opti.subject_to(opti.bounded(b[i, 2 * ax], pts[:, ax], b[i, 2 * ax + 1]))
        az = A[ks, 2] + GRAVITY
        opti.subject_to(A[ks, 0] ** 2 + A[ks, 1] ** 2 + az**2 <= f2)
    if start_from is not None:
        if start_from.num_segments != S:
            raise SolverError(
                f"start_from has {start_from.num_segments} pieces for a corridor of {S} boxes"
            )
        p0, v0, a0, T0 = _from_trajectory(problem, start_from)
        opti.set_initial(V, v0)
        opti.set_initial(A, a0)
    else:
        p0, T0 = _initial(problem, joins)
    opti.set_initial(P, p0)
    opti.set_initial(T, T0)
    opti.solver(
        "ipopt",
        {"print_time": False},
        {"print_level": 0, "max_iter": max_iterations, "tol": 1e-8, "sb": "yes"},
    )
    try:
        sol = opti.solve()
    except RuntimeError as exc:
        raise SolverError(
            f"the point-mass problem did not converge ({opti.stats()['return_status']}): {exc}"
        ) from None
    Pv, Vv, Av = (np.asarray(sol.value(x)).reshape(-1, 3) for x in (P, V, A))
    Tv = np.atleast_1d(np.asarray(sol.value(T), float))
    traj = _trajectory(Pv, Vv, Av, Tv, N)
    problem_found = _check(problem, Pv, Vv, Av, Tv)
    if problem_found:
        raise SolverError(f"the point-mass solution breaks a constraint: {problem_found}")
    return PointMassSolution(traj, Tv, int(opti.stats()["iter_count"]), time.perf_counter() - t0)


def _trajectory(
    P: np.ndarray, V: np.ndarray, A: np.ndarray, T: np.ndarray, N: int
) -> PiecewisePolynomial:
    h = np.repeat(T / N, N)
    coeffs = np.zeros((len(h), 3, 4))
    coeffs[:, 0, :3] = P[:-1]
    coeffs[:, 1, :3] = V[:-1]
    coeffs[:, 2, :3] = 0.5 * A
    return PiecewisePolynomial(np.concatenate([[0.0], np.cumsum(h)]), coeffs)


def _check(
    problem: PointMassProblem, P: np.ndarray, V: np.ndarray, A: np.ndarray, T: np.ndarray
) -> str:
    """'' when the solution keeps every constraint within TOLERANCE, else the first broken."""
    N = problem.intervals
    b = problem.boxes
    h = np.repeat(T / N, N)[:, None]
    box = np.repeat(b, N, axis=0)
    dyn = np.abs(P[1:] - (P[:-1] + h * V[:-1] + 0.5 * h**2 * A)).max()
    dyn = max(dyn, np.abs(V[1:] - (V[:-1] + h * A)).max())
    if dyn > TOLERANCE:
        return f"the dynamics are off by {dyn:.2e}"
    for pts in (P[:-1], P[:-1] + 0.5 * h * V[:-1], P[1:]):
        out = max(np.max(box[:, 0::2] - pts), np.max(pts - box[:, 1::2]))
        if out > TOLERANCE:
            return f"a step leaves its box by {out:.2e} m"
    f = np.linalg.norm(A + np.array([0.0, 0.0, GRAVITY]), axis=1).max()
    if f > problem.thrust_accel + TOLERANCE:
        return f"the thrust {f:.6g} exceeds {problem.thrust_accel:.6g} m/s^2"
    if np.abs(V[[0, -1]]).max() > TOLERANCE:
        return "the trajectory is not at rest at both ends"
    return ""
