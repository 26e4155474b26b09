"""Clarabel backend: the sparse coefficient QP by an interior-point method (robust where
ADMM stalls, e.g. corridor problems with thousands of inequality rows)."""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp
from quadlab.trajopt.errors import SolverError
from quadlab.trajopt.qp.assembly import assemble, coefficients_from_vector
from quadlab.trajopt.qp.osqp_backend import trajectory_from_normalised
from quadlab.trajopt.qp.problem import MinDerivativeProblem
from quadlab.trajopt.qp.solution import QPSolution


def solve_clarabel(problem: MinDerivativeProblem) -> QPSolution:
    """Solve with Clarabel; raises SolverError unless it reports the problem solved."""
    import clarabel

    t0 = time.perf_counter()
    qp = assemble(problem)
    a = qp.A.tocsr()
    neq = qp.num_equalities
    ineq = a[neq:]
    lo, hi = qp.lower[neq:], qp.upper[neq:]
    up, dn = np.isfinite(hi), np.isfinite(lo)
    # Clarabel form: A x + s = b, s in cones. Equalities: zero cone; a x <= hi: s = hi - a x >= 0;
    # a x >= lo: s = a x - lo >= 0, i.e. (-a) x + s = -lo.
    big = sp.vstack([a[:neq], ineq[up], -ineq[dn]], format="csc")
    b = np.concatenate([qp.lower[:neq], hi[up], -lo[dn]])
    cones = [clarabel.ZeroConeT(neq)]
    if up.sum() + dn.sum():
        cones.append(clarabel.NonnegativeConeT(int(up.sum() + dn.sum())))
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    solver = clarabel.DefaultSolver(
        sp.csc_matrix(sp.triu(qp.P)), np.zeros(qp.P.shape[0]), big, b, cones, settings
    )
    res = solver.solve()
    status = str(res.status)
    # "AlmostSolved" (reduced accuracy) is accepted: every trajectory is checked afterwards
    if "Solved" not in status:
        raise SolverError(f"Clarabel did not solve the trajectory QP: status {status}")
    z = np.asarray(res.x)
    cost = 0.5 * float(z @ (qp.P @ z))
    traj = trajectory_from_normalised(coefficients_from_vector(z, problem), problem)
    return QPSolution(traj, cost, "clarabel", time.perf_counter() - t0, status)
