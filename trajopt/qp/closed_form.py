"""Closed-form backend for the equality-only problem (Richter, Bry & Roy, 2013).

The free variables are the derivatives of orders 1..r-1 at interior waypoints; the cost is
a block-tridiagonal quadratic in them, solved by block elimination in O(M) time. Problems
with inequality constraints need a QP backend (OSQP or cvxpy).
"""

from __future__ import annotations

import time

from quadlab.trajopt.errors import TrajoptError
from quadlab.trajopt.qp._closed_form_kernel import closed_form
from quadlab.trajopt.qp.problem import MinDerivativeProblem
from quadlab.trajopt.qp.solution import QPSolution
from quadlab.trajopt.trajectory import PiecewisePolynomial


def solve_closed_form(problem: MinDerivativeProblem) -> QPSolution:
    """Solve an equality-only MinDerivativeProblem exactly."""
    free = problem.free_waypoints
    if (problem.constraints is not None and len(problem.constraints)) or (
        free is not None and free.any()
    ):
        raise TrajoptError(
            "the closed-form backend handles equality constraints only; use 'osqp' or 'cvxpy'"
        )
    t0 = time.perf_counter()
    r = problem.order
    breaks, coeffs, cost = closed_form(
        problem.durations,
        problem.waypoints,
        problem.start_derivatives,
        problem.end_derivatives,
        r,
    )
    traj = PiecewisePolynomial.trusted(breaks, coeffs)
    return QPSolution(traj, float(cost), "closed_form", time.perf_counter() - t0)
