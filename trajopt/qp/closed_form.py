"""Closed-form backend for the equality-only problem (Richter, Bry & Roy, 2013).

The free variables are the derivatives of orders 1..r-1 at interior waypoints; the cost is
a block-tridiagonal quadratic in them, solved by block elimination in O(M) time. Problems
with inequality constraints need a QP backend (OSQP or cvxpy).
"""

from __future__ import annotations

import time
from functools import lru_cache

import numpy as np
from quadlab.trajopt.basis import endpoint_hessian, endpoint_matrix
from quadlab.trajopt.errors import TrajoptError
from quadlab.trajopt.qp._closed_form_kernel import closed_form
from quadlab.trajopt.qp.problem import MinDerivativeProblem
from quadlab.trajopt.qp.solution import QPSolution
from quadlab.trajopt.trajectory import PiecewisePolynomial


@lru_cache(maxsize=8)
def _ainv(r: int) -> np.ndarray:
    return np.linalg.inv(endpoint_matrix(r))


@lru_cache(maxsize=8)
def _hessian(r: int) -> np.ndarray:
    return np.array(endpoint_hessian(r))


@lru_cache(maxsize=8)
def _gauss(r: int) -> tuple[np.ndarray, np.ndarray]:
    """r-point Gauss-Legendre nodes on [0, 1] and weights summing to 1 (exact for the
    squared r-th derivative of a degree 2r - 1 piece)."""
    x, w = np.polynomial.legendre.leggauss(r)
    return (x + 1.0) / 2.0, w / 2.0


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
        _hessian(r),
        _ainv(r),
        *_gauss(r),
        r,
    )
    traj = PiecewisePolynomial.trusted(breaks, coeffs)
    return QPSolution(traj, float(cost), "closed_form", time.perf_counter() - t0)
