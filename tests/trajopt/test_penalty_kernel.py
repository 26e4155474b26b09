"""The corridor penalty's compiled kernel (``_penalty_kernel.corridor_penalty``) against an
independent statement of the same objective in casadi (its automatic derivative gives the
gradient), against central finite differences, and its snap term against quadrature."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from quadlab.trajopt.limits import GRAVITY, DynamicLimits
from quadlab.trajopt.spatiotemporal import CorridorProblem, TrackingBudget
from quadlab.trajopt.spatiotemporal import lbfgs_backend as lb
from quadlab.trajopt.spatiotemporal._penalty_kernel import corridor_penalty
from quadlab.trajopt.spatiotemporal.minco import MincoSystem

LIMITS = DynamicLimits(thrust_fraction=0.8, max_tilt=1.047, max_speed=6.0, max_body_rate=30.0)


def _chain(S: int, budget: TrackingBudget) -> CorridorProblem:
    """S unit boxes along x, each overlapping the next by 0.2 m, 1 m high."""
    boxes = np.array([[i - 0.1, i + 1.1, -0.5, 0.5, 0.5, 1.5] for i in range(S)], float)
    return CorridorProblem(boxes, [0.3, 0.0, 1.0], [S - 0.3, 0.1, 1.1], LIMITS, budget)


def _casadi_objective(problem: CorridorProblem) -> ca.Function:
    """(c (8S, 3), T (S,), weight) -> (objective, d/dc, explicit d/dT, budgets (S,)): the
    penalised objective stated as in ``lbfgs_backend``'s docstring, differentiated by casadi."""
    p, S, lim, bd = problem, problem.pieces, problem.limits, problem.budget
    tight = 1 - lb.TIGHTENING
    fmax, vmax = lim.thrust_accel * tight, lim.max_speed * tight
    tan2 = np.tan(lim.max_tilt) ** 2 * tight
    floor_z = p.vertical_floor / tight
    jmax = lim.max_body_rate * p.vertical_floor * tight
    T, c, w = ca.SX.sym("T", S), ca.SX.sym("c", 8 * S, 3), ca.SX.sym("w")
    P = [ca.DM(lb._points(k)) for k in range(4)]
    cost, pen, prev, budgets = 0, 0, None, []
    for i in range(S):
        ci, Ti = c[8 * i : 8 * i + 8, :], T[i]
        # the snap integral of the real-time coefficients, term by term
        for a in range(4, 8):
            for b in range(4, 8):
                fa = a * (a - 1) * (a - 2) * (a - 3)
                fb = b * (b - 1) * (b - 2) * (b - 3)
                ex = a + b - 7
                cost += p.weight * fa * fb * Ti**ex / ex * ca.sum2(ci[a, :] * ci[b, :])
        cost += Ti
        q = ci * ca.repmat(ca.vertcat(*[Ti**n for n in range(8)]), 1, 3)
        pos, vel = P[0] @ q, P[1] @ q / Ti
        acc, jerk = P[2] @ q / Ti**2, P[3] @ q / Ti**3
        fz = acc[:, 2] + GRAVITY
        a2, j2 = ca.sum2(acc**2), ca.sum2(jerk**2)
        jn = ca.sum1(j2**lb.SMOOTH_MAX) ** (1 / lb.SMOOTH_MAX)
        an = ca.sum1(a2**lb.SMOOTH_MAX) ** (1 / lb.SMOOTH_MAX)
        m = lb.SMOOTH_MAX
        jb, ab = (
            (jn, an)
            if prev is None
            else ((jn**m + prev[0] ** m) ** (1 / m), (an**m + prev[1] ** m) ** (1 / m))
        )
        prev = (jn, an)
        e = (
            bd.floor
            + bd.extras(S)[i]
            + bd.scales(S)[i]
            * (bd.jerk_gain * ca.sqrt(jb + 1e-12) + bd.accel_gain * ca.sqrt(ab + 1e-12))
        )
        budgets.append(e)
        slack, kept = lb._corridor_slack(p, i), ca.DM(lb._kept(p, i)) * (1 + lb.TIGHTENING)
        lo = ca.DM(p.boxes[i][0::2][None, :] + slack)
        hi = ca.DM(p.boxes[i][1::2][None, :] - slack)
        viol = ca.vertcat(
            ca.vec(lo + kept * e - pos) / 0.01,
            ca.vec(pos - hi + kept * e) / 0.01,
            ca.sum2(vel**2) / vmax**2 - 1,
            (ca.sum2(acc[:, :2] ** 2) + fz**2) / fmax**2 - 1,
            (ca.sum2(acc[:, :2] ** 2) - tan2 * fz**2) / GRAVITY**2,
            (floor_z - fz) / GRAVITY,
            j2 / jmax**2 - 1,
        )
        pen += ca.sum1(ca.fmax(viol, 0) ** 3)
    obj = cost + w * pen
    return ca.Function(
        "obj", [c, T, w], [obj, ca.gradient(obj, c), ca.gradient(obj, T), ca.vertcat(*budgets)]
    )


def _point(problem: CorridorProblem, seed: int, spread: float):
    """(c, T): MINCO through joins moved by ~spread m from the overlaps' centres, at
    durations 0.3-1.5x trapezoidal (some constraints broken, some kept)."""
    rng = np.random.default_rng(seed)
    q0, T0 = lb._initial(problem, None)
    T = T0 * rng.uniform(0.3, 1.5, problem.pieces)
    q = q0 + rng.normal(0.0, spread, q0.shape)
    return MincoSystem(problem.pieces).coefficients(T, problem.start, q, problem.goal), T


def _kernel(problem: CorridorProblem, c, T, weight):
    return corridor_penalty(c, T, *lb._kernel_constants(problem), weight, lb.SMOOTH_MAX, lb.MU)


BUDGETS = st.builds(
    lambda f, j, a, seed: (f, j, a, seed),
    st.floats(0.0, 0.02),
    st.floats(0.0, 1e-3),
    st.floats(0.0, 1e-2),
    st.integers(0, 2**31 - 1),
)


@settings(max_examples=30, deadline=None)
@given(st.integers(1, 6), BUDGETS, st.sampled_from([1e3, 1e6]), st.floats(0.0, 0.3))
def test_the_kernel_is_the_stated_objective_and_its_gradient(S, budget, weight, spread):
    # objective and budgets to 1e-12 relative, gradients to 1e-9 of their largest entry
    floor, jg, ag, seed = budget
    rng = np.random.default_rng(seed)
    b = TrackingBudget(
        floor,
        jg,
        ag,
        extra=tuple(rng.uniform(0, 0.03, S)),
        scale=tuple(rng.uniform(1, 2, S)),
    )
    problem = _chain(S, b)
    c, T = _point(problem, seed, spread)
    f, gc, gT, e = (np.asarray(v) for v in _casadi_objective(problem)(c, T, weight))
    fk, gck, gTk, ek = _kernel(problem, c, T, weight)
    assert fk == pytest.approx(f.item(), rel=1e-10)  # a sum of terms up to 1e12 times apart
    np.testing.assert_allclose(ek, e.ravel(), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(gck, gc, rtol=0, atol=1e-9 * np.abs(gc).max())
    np.testing.assert_allclose(gTk, gT.ravel(), rtol=0, atol=1e-9 * np.abs(gT).max())


def test_the_kernel_gradient_against_finite_differences():
    # at a point breaking the corridor, speed and budget constraints: central differences
    # (step 1e-7 relative) agree to 1e-5 of the gradient's largest entry
    problem = _chain(3, TrackingBudget(0.01, 3e-4, 5e-3, extra=(0, 0.02, 0.01)))
    c, T = _point(problem, 7, 0.25)
    f, gc, gT, _ = _kernel(problem, c, T, 1e3)
    assert f > np.sum(T) + 1.0  # penalties are active
    h = 1e-7
    fd_c = np.zeros_like(c)
    for idx in np.ndindex(c.shape):
        d = np.zeros_like(c)
        d[idx] = h * max(1.0, abs(c[idx]))
        fd_c[idx] = (_kernel(problem, c + d, T, 1e3)[0] - _kernel(problem, c - d, T, 1e3)[0]) / (
            2 * d[idx]
        )
    fd_T = np.zeros_like(T)
    for i in range(len(T)):
        d = np.zeros_like(T)
        d[i] = h * T[i]
        fd_T[i] = (_kernel(problem, c, T + d, 1e3)[0] - _kernel(problem, c, T - d, 1e3)[0]) / (
            2 * d[i]
        )
    np.testing.assert_allclose(gc, fd_c, rtol=0, atol=1e-5 * np.abs(gc).max())
    np.testing.assert_allclose(gT, fd_T, rtol=0, atol=1e-5 * np.abs(gT).max())


def test_the_snap_term_is_the_integral_of_snap_squared():
    # with no penalty, objective - sum T = weight * integral |d^4 p / dt^4|^2 dt (1e-6 rel)
    problem = _chain(2, TrackingBudget())
    c, T = _point(problem, 3, 0.1)
    f = _kernel(problem, c, T, 0.0)[0]
    total = 0.0
    for i in range(2):
        t = np.linspace(0.0, T[i], 20001)
        for k in range(3):
            snap = np.polynomial.polynomial.polyder(c[8 * i : 8 * i + 8, k], 4)
            total += np.trapezoid(np.polynomial.polynomial.polyval(t, snap) ** 2, t)
    assert f - T.sum() == pytest.approx(problem.weight * total, rel=1e-6)
