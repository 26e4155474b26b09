"""The corridor problem solved by a penalty method (GCOPTER's, Wang et al., T-RO 2022):
the joins q and durations T are the unknowns, the pieces their MINCO minimum-snap
trajectory (``minco``), and every constraint a cubic penalty on the Bernstein coefficients
of the pieces' derivatives, whose exact gradient casadi gives through the banded solve;
scipy's L-BFGS-B minimises it with the joins bounded by the boxes' overlaps and the
durations by the problem's bounds, under rising penalty weights.

The penalties act on constraints tightened by ``TIGHTENING``, so what a finite weight leaves
of a violation falls inside the true constraints; the result is then checked against the
true ones on its Bernstein coefficients (the convex-hull property makes that exact for all
t), and a result that breaks one raises ``SolverError``: never an unchecked trajectory.
"""

from __future__ import annotations

import time

import numpy as np
from quadlab.trajopt.basis import control_point_matrix
from quadlab.trajopt.errors import SolverError
from quadlab.trajopt.limits import GRAVITY
from quadlab.trajopt.spatiotemporal.minco import DEGREE, minco_rhs, minco_system, snap_cost_matrix
from quadlab.trajopt.spatiotemporal.problem import CorridorProblem
from quadlab.trajopt.spatiotemporal.solution import CorridorSolution
from quadlab.trajopt.time_allocation import trapezoidal_times_within
from quadlab.trajopt.trajectory import PiecewisePolynomial

TIGHTENING = 0.01
"""Relative tightening of the limits in the penalties (the corridor's: ``CORRIDOR_SLACK``)."""
CORRIDOR_SLACK = 0.002
"""m the penalised corridor keeps inside the true one."""
WEIGHTS = (1e2, 1e4, 1e6)
"""Penalty weights of the continuation (each round starts from the last)."""
SMOOTH_MAX = 4
"""The p of the p-norm that bounds a piece's largest |jerk|^2 and |a|^2 from above."""


def _points(k: int) -> np.ndarray:
    """(8 - k, 8): Bernstein coefficients of the k-th derivative (normalised time) from a
    degree-7 piece's normalised coefficients (``basis.control_point_matrix``)."""
    return control_point_matrix(DEGREE, k, 1)


def _piece_terms(problem: CorridorProblem, i: int, c, T, prev):
    """(violations, squared jerk and acceleration p-norms) of piece i; ``prev`` are the
    previous piece's p-norms (for the budget) or None."""
    import casadi as ca

    lim = problem.limits
    bd = problem.budget
    tight = 1 - TIGHTENING
    fmax, vmax = lim.thrust_accel * tight, lim.max_speed * tight
    tan2 = np.tan(lim.max_tilt) ** 2 * tight
    floor_z = problem.vertical_floor / tight
    jmax = lim.max_body_rate * problem.vertical_floor * tight
    q = c * ca.repmat(ca.vertcat(*[T**n for n in range(DEGREE + 1)]), 1, 3)  # normalised
    b = ca.DM(_points(0)) @ q
    vel = ca.DM(_points(1)) @ q / T
    acc = ca.DM(_points(2)) @ q / T**2
    jerk = ca.DM(_points(3)) @ q / T**3
    fz = acc[:, 2] + GRAVITY
    a2 = ca.sum2(acc**2)
    j2 = ca.sum2(jerk**2)
    p = SMOOTH_MAX
    jn = ca.sum1(j2**p) ** (1 / p)
    an = ca.sum1(a2**p) ** (1 / p)
    jb, ab = (
        (jn, an)
        if prev is None
        else ((jn**p + prev[0] ** p) ** (1 / p), (an**p + prev[1] ** p) ** (1 / p))
    )
    e = (
        bd.floor
        + bd.extras(problem.pieces)[i]
        + bd.jerk_gain * ca.sqrt(jb + 1e-12)
        + bd.accel_gain * ca.sqrt(ab + 1e-12)
    )
    box = problem.boxes[i]
    slack = _corridor_slack(problem, i)
    lo = ca.DM(box[0::2][None, :] + slack)
    hi = ca.DM(box[1::2][None, :] - slack)
    viol = [
        ca.vec(lo + e - b) / 0.01,
        ca.vec(b - hi + e) / 0.01,
        ca.sum2(vel**2) / vmax**2 - 1,
        (ca.sum2(acc[:, :2] ** 2) + fz**2) / fmax**2 - 1,
        (ca.sum2(acc[:, :2] ** 2) - tan2 * fz**2) / GRAVITY**2,
        (floor_z - fz) / GRAVITY,
        j2 / jmax**2 - 1,
    ]
    return ca.vertcat(*viol), (jn, an), e


def _corridor_slack(problem: CorridorProblem, i: int) -> np.ndarray:
    """(8, 1) CORRIDOR_SLACK per Bernstein coefficient of piece i, but none on the ones fixed
    at the start or goal (the problem checked those keep the budget)."""
    slack = np.full((DEGREE + 1, 1), CORRIDOR_SLACK)
    if i == 0:
        slack[:4] = 0.0
    if i == problem.pieces - 1:
        slack[4:] = 0.0
    return slack


def _initial(problem: CorridorProblem, joins: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """(joins (S-1, 3), durations (S,)) to start from: the given joins (clipped into the
    overlaps) or the overlaps' centres; trapezoidal times at the limits' speed and
    acceleration."""
    lo, hi = problem.overlaps
    q = 0.5 * (lo + hi) if joins is None else np.clip(joins, lo, hi)
    wps = np.vstack([problem.start, q, problem.goal])
    T = 1.5 * trapezoidal_times_within(wps, problem.limits)
    return q, np.clip(T, problem.min_duration, problem.max_duration)


def solve_corridor(
    problem: CorridorProblem,
    *,
    joins: np.ndarray | None = None,
    max_iterations: int = 2000,
) -> CorridorSolution:
    """Solve ``problem`` (see the module's docstring).

    Args:
        problem: the CorridorProblem.
        joins: (S - 1, 3) joins to start from (e.g. ``corridor.grow_corridor``'s), or None
            for the overlaps' centres.
        max_iterations: L-BFGS-B iterations per penalty weight.

    Raises:
        SolverError: L-BFGS-B failed, or the result breaks a constraint (which one, where).
    """
    import casadi as ca
    from scipy.optimize import minimize

    t0 = time.perf_counter()
    p = problem
    S = p.pieces
    nq = 3 * (S - 1)
    z = ca.MX.sym("z", nq + S)
    Tsx = ca.SX.sym("T", S)
    fM = ca.Function("M", [Tsx], [minco_system(Tsx, S)])
    qsx = ca.SX.sym("q", S - 1, 3)
    fB = ca.Function("B", [qsx], [minco_rhs(p.start, qsx, p.goal, S)])
    csx = ca.SX.sym("c", 8 * S, 3)
    wsx = ca.SX.sym("w")
    cost = 0
    pen = 0
    prev = None
    budgets = []
    for i in range(S):
        ci = csx[8 * i : 8 * i + 8, :]
        Hi = snap_cost_matrix(Tsx[i])
        cost += Tsx[i] + p.weight * ca.sum1(ca.sum2(ci * (Hi @ ci)))
        v, prev, e = _piece_terms(p, i, ci, Tsx[i], prev)
        budgets.append(e)
        pen += ca.sum1(ca.fmax(v, 0) ** 3)
    fObj = ca.Function("obj", [csx, Tsx, wsx], [cost + wsx * pen])
    fBudget = ca.Function("budget", [csx, Tsx], [ca.vertcat(*budgets)])
    qz = ca.reshape(z[:nq], S - 1, 3) if S > 1 else ca.MX.zeros(0, 3)
    Tz = z[nq:]
    cz = ca.solve(fM(Tz), fB(qz) if S > 1 else fB(ca.DM.zeros(0, 3)))
    w = ca.MX.sym("w")
    obj = fObj(cz, Tz, w)
    fg = ca.Function("fg", [z, w], [obj, ca.gradient(obj, z)])
    fc = ca.Function("c", [z], [cz])

    q0, T0 = _initial(p, joins)
    x = np.concatenate([q0.ravel(order="F"), T0])
    lo, hi = p.overlaps
    bounds = [(a, b) for a, b in zip(lo.ravel(order="F"), hi.ravel(order="F"), strict=True)]
    bounds += [(p.min_duration, p.max_duration)] * S
    iterations = 0
    for weight in WEIGHTS:

        def fun(zz: np.ndarray, weight: float = weight) -> tuple[float, np.ndarray]:
            try:
                f, g = fg(zz, weight)
            except RuntimeError:
                return np.inf, np.zeros_like(zz)
            return float(f), np.asarray(g).ravel()

        res = minimize(
            fun,
            x,
            jac=True,
            method="L-BFGS-B",
            bounds=bounds,
            options={"maxiter": max_iterations, "maxcor": 20, "ftol": 1e-12, "gtol": 1e-7},
        )
        if not np.all(np.isfinite(res.x)):
            raise SolverError(f"the corridor problem diverged (L-BFGS-B: {res.message})")
        x = res.x
        iterations += int(res.nit)
    c = np.asarray(fc(x))
    T = x[nq:]
    coeffs = np.zeros((S, DEGREE + 1, 4))
    coeffs[:, :, :3] = c.reshape(S, DEGREE + 1, 3)
    traj = PiecewisePolynomial(np.concatenate([[0.0], np.cumsum(T)]), coeffs)
    budget = np.asarray(fBudget(c, T)).ravel()
    check = check_solution(p, traj, budget)
    if check:
        raise SolverError(
            f"the corridor problem did not converge to a feasible trajectory: {check}"
        )
    jb, ab = _bounds(traj)
    return CorridorSolution(
        traj,
        T.copy(),
        budget,
        jb,
        ab,
        float(res.fun),
        iterations,
        time.perf_counter() - t0,
        bool(res.success),
        str(res.message),
    )


def _derivative_points(traj: PiecewisePolynomial, k: int) -> np.ndarray:
    """(S, 8 - k, 3) Bernstein coefficients of each piece's k-th derivative (real time)."""
    n = np.arange(DEGREE + 1)
    T = traj.durations[:, None, None]
    q = traj.coeffs[:, :, :3] * T ** n[None, :, None]
    return np.einsum("mn,snk->smk", _points(k), q) / T**k


def _bounds(traj: PiecewisePolynomial) -> tuple[np.ndarray, np.ndarray]:
    """(S,) each piece's largest |jerk| and |acceleration| Bernstein coefficient."""
    jerk = np.linalg.norm(_derivative_points(traj, 3), axis=2)
    acc = np.linalg.norm(_derivative_points(traj, 2), axis=2)
    return jerk.max(axis=1), acc.max(axis=1)


def check_solution(problem: CorridorProblem, traj: PiecewisePolynomial, budget: np.ndarray) -> str:
    """'' when ``traj`` keeps every constraint of ``problem`` for all t (checked on its
    Bernstein coefficients against the true limits and the boxes shrunk by ``budget``),
    else the first broken one with its piece."""
    lim = problem.limits
    bern, vel, acc, jerk = (_derivative_points(traj, k) for k in range(4))
    f = acc + np.array([0.0, 0.0, GRAVITY])
    tol = 1e-9
    for i in range(problem.pieces):
        box = problem.boxes[i]
        out = max(np.max(box[0::2] + budget[i] - bern[i]), np.max(bern[i] - box[1::2] + budget[i]))
        if out > tol:
            return f"piece {i} leaves its corridor box (less the budget {budget[i]:.3f} m) by {out:.2e} m"
        checks = (
            ("speed", np.linalg.norm(vel[i], axis=1).max(), lim.max_speed),
            ("thrust", np.linalg.norm(f[i], axis=1).max(), lim.thrust_accel),
            (
                "tilt",
                np.max(np.linalg.norm(f[i][:, :2], axis=1) / f[i][:, 2]),
                np.tan(lim.max_tilt),
            ),
            ("vertical thrust floor", -f[i][:, 2].min(), -problem.vertical_floor),
            (
                "jerk for the body rate",
                np.linalg.norm(jerk[i], axis=1).max(),
                lim.max_body_rate * problem.vertical_floor,
            ),
        )
        for name, value, bound in checks:
            if value > bound * (1 + tol) + tol:
                return f"piece {i} breaks the {name} bound ({value:.4g} > {bound:.4g})"
    if (
        np.linalg.norm(traj.evaluate(0.0) - problem.start) > 1e-6
        or np.linalg.norm(traj.evaluate(traj.duration) - problem.goal) > 1e-6
    ):
        return "the trajectory does not start and end at the problem's start and goal"
    return ""
