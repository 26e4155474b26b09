"""``solve``: pick a backend for a MinDerivativeProblem."""

from __future__ import annotations

from quadlab.trajopt.errors import TrajoptError
from quadlab.trajopt.qp.problem import MinDerivativeProblem
from quadlab.trajopt.qp.solution import QPSolution

BACKENDS = ("closed_form", "osqp", "cvxpy", "clarabel")
"""Backend names: closed_form (equality-only, O(M)), osqp (sparse QP, ADMM), cvxpy (the
readable reference), clarabel (sparse QP, interior point)."""


def solve(problem: MinDerivativeProblem, backend: str | None = None) -> QPSolution:
    """Solve ``problem``. Default backend: closed_form without inequalities, else osqp."""
    has_ineq = problem.constraints is not None and len(problem.constraints) > 0
    has_ineq = has_ineq or (
        problem.free_waypoints is not None and bool(problem.free_waypoints.any())
    )
    name = backend or ("osqp" if has_ineq else "closed_form")
    if name == "closed_form":
        from quadlab.trajopt.qp.closed_form import solve_closed_form

        return solve_closed_form(problem)
    if name == "osqp":
        from quadlab.trajopt.qp.osqp_backend import solve_osqp

        return solve_osqp(problem)
    if name == "clarabel":
        from quadlab.trajopt.qp.clarabel_backend import solve_clarabel

        return solve_clarabel(problem)
    if name == "cvxpy":
        from quadlab.trajopt.qp.cvxpy_backend import solve_cvxpy

        return solve_cvxpy(problem)
    raise TrajoptError(f"unknown backend {name!r} (expected one of {BACKENDS})")
