"""OSQP backend: the sparse coefficient QP (the default once inequalities are present)."""

from __future__ import annotations

import time

import numpy as np
from quadlab.trajopt.basis import to_real_coefficients
from quadlab.trajopt.errors import SolverError
from quadlab.trajopt.qp.assembly import assemble, coefficients_from_vector
from quadlab.trajopt.qp.problem import MinDerivativeProblem
from quadlab.trajopt.qp.solution import QPSolution
from quadlab.trajopt.trajectory import PiecewisePolynomial

SETTINGS = {
    "eps_abs": 1e-5,
    "eps_rel": 1e-5,
    "max_iter": 50000,
    "polishing": True,
    "verbose": False,
}
"""OSQP settings: 1e-5 tolerances, then solution polishing (an exact KKT solve on the
active set), so backends agree to 1e-6 or better; tighter eps (1e-7) stalls ADMM at
N = 100 segments while adding nothing once polishing succeeds."""


def trajectory_from_normalised(q: np.ndarray, problem: MinDerivativeProblem) -> PiecewisePolynomial:
    """PiecewisePolynomial from (M, D + 1, 3) normalised coefficients."""
    c = to_real_coefficients(q, problem.durations)
    coeffs = np.zeros((c.shape[0], c.shape[1], 4))
    coeffs[:, :, :3] = c
    return PiecewisePolynomial(np.concatenate([[0.0], np.cumsum(problem.durations)]), coeffs)


def solve_osqp(problem: MinDerivativeProblem, **settings: object) -> QPSolution:
    """Solve with OSQP; raises SolverError unless OSQP reports the problem solved."""
    import osqp

    t0 = time.perf_counter()
    qp = assemble(problem)
    solver = osqp.OSQP()
    solver.setup(
        qp.P, np.zeros(qp.P.shape[0]), qp.A, qp.lower, qp.upper, **{**SETTINGS, **settings}
    )
    res = solver.solve(raise_error=False)
    if str(res.info.status) == "solved" and res.info.status_polish != 1:
        # polishing could not identify the active set: refine by ADMM from the warm start
        solver.update_settings(eps_abs=1e-9, eps_rel=1e-9)
        res = solver.solve(raise_error=False)
    status = str(res.info.status)
    if status not in ("solved",):
        raise SolverError(f"OSQP did not solve the trajectory QP: status {status!r}")
    z = np.asarray(res.x)
    cost = 0.5 * float(z @ (qp.P @ z))
    traj = trajectory_from_normalised(coefficients_from_vector(z, problem), problem)
    return QPSolution(traj, cost, "osqp", time.perf_counter() - t0, status)
