"""cvxpy backend: the readable reference formulation, written segment by segment."""

from __future__ import annotations

import time

import numpy as np
from quadlab.trajopt.basis import cost_hessian, derivative_row
from quadlab.trajopt.errors import SolverError
from quadlab.trajopt.qp.osqp_backend import trajectory_from_normalised
from quadlab.trajopt.qp.problem import MinDerivativeProblem
from quadlab.trajopt.qp.solution import QPSolution


def solve_cvxpy(problem: MinDerivativeProblem, solver: str = "CLARABEL") -> QPSolution:
    """Solve with cvxpy (Clarabel by default); raises SolverError unless optimal."""
    import cvxpy as cp

    t0 = time.perf_counter()
    r, d, m = problem.order, problem.degree, problem.num_segments
    t, w = problem.durations, problem.waypoints
    # cost: T^(1 - 2r) q^T H q per segment and axis, with H = R^T R
    evals, evecs = np.linalg.eigh(cost_hessian(d, r))
    root = (evecs * np.sqrt(np.clip(evals, 0, None))).T
    q = [cp.Variable((d + 1, 3)) for _ in range(m)]  # normalised coefficients of segment i
    cost = sum(t[i] ** (1 - 2 * r) * cp.sum_squares(root @ q[i]) for i in range(m))

    def deriv(i: int, k: int, s: float):  # (3,) k-th time derivative at s on segment i, times T_i^k
        return derivative_row(d, k, s) @ q[i]

    cons = []
    for i in range(m):
        free = problem.free_waypoints
        if free is None or not free[i]:
            cons.append(deriv(i, 0, 0.0) == w[i])
        if free is None or not free[i + 1]:
            cons.append(deriv(i, 0, 1.0) == w[i + 1])
        else:  # a free waypoint: positions continuous across it
            cons.append(deriv(i, 0, 1.0) == deriv(i + 1, 0, 0.0))
    for k in range(1, r):
        for j in range(1, m):  # continuity of derivative k at interior waypoint j
            cons.append((t[j] / t[j - 1]) ** k * deriv(j - 1, k, 1.0) == deriv(j, k, 0.0))
        cons.append(deriv(0, k, 0.0) == problem.start_derivatives[k - 1] * t[0] ** k)
        cons.append(deriv(m - 1, k, 1.0) == problem.end_derivatives[k - 1] * t[-1] ** k)
    c = problem.constraints
    if c is not None:
        for i, tau, k, direction, lo, hi in zip(
            c.segment, c.tau, c.order, c.direction, c.lower, c.upper, strict=True
        ):
            value = direction @ deriv(int(i), int(k), float(tau / t[i])) / t[i] ** int(k)
            if np.isfinite(lo):
                cons.append(value >= lo)
            if np.isfinite(hi):
                cons.append(value <= hi)
    prob = cp.Problem(cp.Minimize(cost), cons)
    try:
        prob.solve(solver=solver, tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10)
    except cp.SolverError as exc:
        raise SolverError(f"cvxpy/{solver} failed on the trajectory QP: {exc}") from None
    if prob.status != cp.OPTIMAL:
        raise SolverError(f"cvxpy/{solver} did not solve the trajectory QP: status {prob.status!r}")
    qn = np.stack([qi.value for qi in q])
    traj = trajectory_from_normalised(qn, problem)
    return QPSolution(
        traj, float(prob.value), f"cvxpy-{solver.lower()}", time.perf_counter() - t0, prob.status
    )
