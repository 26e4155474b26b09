"""The QP layer: backends agree, continuity, interpolation, optimality, constant velocity."""

from __future__ import annotations

import numpy as np
import pytest
from quadlab.trajopt import (
    BACKENDS,
    LinearConstraints,
    MinDerivativeProblem,
    TrajoptError,
    constant_velocity,
    min_snap,
    solve,
)
from quadlab.trajopt.basis import to_real_coefficients


def random_problem(seed: int, m: int = 8, order: int = 4) -> MinDerivativeProblem:
    rng = np.random.default_rng(seed)
    steps = rng.normal(0, 1, (m, 3))
    steps *= rng.uniform(1, 2, (m, 1)) / np.linalg.norm(steps, axis=1, keepdims=True)
    w = np.vstack([np.zeros(3), np.cumsum(steps, axis=0)])
    return MinDerivativeProblem(w, np.linalg.norm(steps, axis=1), order)


@pytest.mark.parametrize("order", [1, 2, 3, 4])
def test_backends_agree(order):
    p = random_problem(order, order=order)
    sols = {b: solve(p, b) for b in BACKENDS}
    ref = sols["closed_form"]
    t = np.linspace(0, ref.trajectory.duration, 500)
    for b, s in sols.items():
        assert s.cost == pytest.approx(ref.cost, rel=1e-6), b
        np.testing.assert_allclose(
            s.trajectory(t),
            ref.trajectory(t),
            rtol=1e-6,
            atol=1e-6 * np.abs(ref.trajectory(t)).max(),
        )


@pytest.mark.parametrize("order", [2, 3, 4, 6])
def test_closed_form_with_moving_ends_and_uneven_times_matches_clarabel(order):
    """Moving end states, 0.3-3x times, waypoints far from the origin (the solve works on
    position differences). The closed form's cost is its pieces' own cost (the quadrature
    of their squared r-th derivative, exact for these degrees) to 1e-12: computed as a sum
    of squares, not by an identity that cancels (J = f'Hf - u'y was 2.5e-8 off at order 6).
    Against the interior-point QP the tolerance is Clarabel's: it stops at a duality gap
    of tol_gap_rel = 1e-8 relative in its own equilibrated scaling, which puts its cost up
    to a few times that from the optimum in ours (1.1e-8 measured at order 6); 10x."""
    import clarabel

    rng = np.random.default_rng(40 + order)
    base = random_problem(30 + order, m=20, order=order)
    w = base.waypoints + np.array([1e3, -2e3, 5e2])
    t = base.durations * rng.uniform(0.3, 3.0, len(base.durations))
    sd, ed = rng.normal(size=(2, order - 1, 3))
    p = MinDerivativeProblem(w, t, order, sd, ed)
    cf, ref = solve(p), solve(p, "clarabel")
    assert cf.cost == pytest.approx(quadrature_cost(cf.trajectory, order), rel=1e-12)
    gap = clarabel.DefaultSettings().tol_gap_rel
    assert cf.cost == pytest.approx(ref.cost, rel=10 * gap)
    tt = np.linspace(0, cf.trajectory.duration, 400)
    np.testing.assert_allclose(cf.trajectory(tt), ref.trajectory(tt), rtol=0, atol=1e-5)
    np.testing.assert_allclose(cf.trajectory(0.0, 1), sd[0], atol=1e-9)
    np.testing.assert_allclose(cf.trajectory(cf.trajectory.duration, 1), ed[0], atol=1e-9)


@pytest.mark.parametrize("order", [2, 3, 4])
def test_continuity_up_to_2r_minus_2_and_interpolation(order):
    s = solve(random_problem(10 + order, order=order)).trajectory
    p = random_problem(10 + order, order=order)
    np.testing.assert_allclose(s(s.breaks), p.waypoints, atol=1e-9)
    inner = s.breaks[1:-1]
    for k in range(2 * order - 1):
        seg = np.searchsorted(s.breaks, inner, side="right") - 1
        left = np.array(
            [
                np.polynomial.polynomial.polyval(
                    s.durations[i - 1], np.polynomial.polynomial.polyder(s.coeffs[i - 1, :, :3], k)
                )
                for i in seg
            ]
        )
        right = np.array(
            [
                np.polynomial.polynomial.polyval(
                    0.0, np.polynomial.polynomial.polyder(s.coeffs[i, :, :3], k)
                )
                for i in seg
            ]
        )
        scale = max(1.0, np.abs(left).max())
        np.testing.assert_allclose(left, right, atol=1e-7 * scale, err_msg=f"derivative {k}")
    # rest to rest
    for k in range(1, order):
        np.testing.assert_allclose(s(0.0, k), 0.0, atol=1e-9)
        np.testing.assert_allclose(s(s.duration, k), 0.0, atol=1e-8)


def quadrature_cost(traj, r: int) -> float:
    """The objective by its definition, independently of the QP's Hessian: the integral of
    the squared r-th derivative over every segment, by 16-point Gauss-Legendre quadrature
    (exact for the polynomial degrees here, <= 30)."""
    x, wq = np.polynomial.legendre.leggauss(16)
    total = 0.0
    for a, b in zip(traj.breaks[:-1], traj.breaks[1:], strict=True):
        t = a + (b - a) * (x + 1) / 2
        total += (b - a) / 2 * float(np.sum(wq * np.sum(traj(t, r) ** 2, axis=1)))
    return total


@pytest.mark.parametrize("order", [1, 2, 3, 4, 6])
def test_random_feasible_perturbations_never_lower_the_cost(order):
    """The solution's cost is the integral of its squared r-th derivative (by quadrature),
    and no feasible perturbation lowers it: a bump s^r (1 - s)^r on one segment (degree 2r,
    one more than the solution's) keeps every waypoint and the continuity the cost needs
    (derivatives below r), so the optimum over degree-(2r - 1) pieces, which is the optimum
    over all such functions, must not be beaten by it."""
    from quadlab.trajopt import PiecewisePolynomial

    p = random_problem(21 + order, m=5, order=order)
    sol = solve(p)
    r = p.order
    assert quadrature_cost(sol.trajectory, r) == pytest.approx(sol.cost, rel=1e-9)
    P = np.polynomial.polynomial
    bump = P.polymul(P.polypow([0, 1], r), P.polypow([1, -1], r))
    assert len(bump) == 2 * r + 1
    padded = np.zeros((p.num_segments, 2 * r + 1, 4))
    padded[:, : p.degree + 1, :] = sol.trajectory.coeffs
    rng = np.random.default_rng(order)
    for _ in range(20):
        i = rng.integers(p.num_segments)
        coeffs = padded.copy()
        amp = np.append(rng.normal(0, 0.5, 3), 0.0)
        T = p.durations[i]
        coeffs[i] += to_real_coefficients(np.outer(bump, amp)[None], np.array([T]))[0]
        moved = PiecewisePolynomial(sol.trajectory.breaks, coeffs)
        np.testing.assert_allclose(
            moved(sol.trajectory.breaks), sol.trajectory(sol.trajectory.breaks), atol=1e-9
        )
        assert quadrature_cost(moved, r) >= sol.cost * (1 - 1e-12)


def test_constant_velocity_is_the_r1_qp():
    path = np.array([[0, 0, 1], [1, 0, 1], [1, 2, 1], [0.5, 2.5, 1.5]], dtype=float)
    cv = constant_velocity(path, speed=1.0)
    lengths = np.linalg.norm(np.diff(path, axis=0), axis=1)
    np.testing.assert_allclose(cv.durations, lengths)
    t = np.linspace(0, cv.duration, 300)
    speed = np.linalg.norm(cv(t, 1), axis=1)
    np.testing.assert_allclose(speed, 1.0, rtol=1e-12)
    np.testing.assert_array_equal(cv(t, 2), 0.0)
    for b in BACKENDS:
        q = solve(MinDerivativeProblem(path, lengths, 1), b).trajectory
        np.testing.assert_allclose(q(t), cv(t), atol=1e-7)
        np.testing.assert_allclose(q(t, 1), cv(t, 1), atol=1e-6)


def test_constant_velocity_drops_repeated_points_and_checks_speed():
    path = np.array([[0, 0, 0], [0, 0, 0], [2, 0, 0]], dtype=float)
    assert constant_velocity(path, 2.0).duration == pytest.approx(1.0)
    with pytest.raises(TrajoptError, match="speed"):
        constant_velocity(path, 0.0)
    with pytest.raises(TrajoptError, match=r"\(N, 3\)"):
        constant_velocity(np.zeros((3, 2)))


def test_min_snap_boundary_states():
    w = np.array([[0, 0, 0], [1, 0, 0], [2, 1, 0]], dtype=float)
    v0 = np.array([[0.5, 0, 0], [0, 0, 0], [0, 0, 0]])
    tr = min_snap(w, np.array([1.0, 1.5]), start_derivatives=v0)
    np.testing.assert_allclose(tr(0.0, 1), [0.5, 0, 0], atol=1e-9)
    np.testing.assert_allclose(tr(tr.duration, 1), 0.0, atol=1e-9)


def test_inequalities_need_a_qp_backend_and_are_respected():
    p = random_problem(5, m=3, order=4)
    seg = np.repeat(np.arange(3), 20)
    tau = np.concatenate([np.linspace(0, T, 20) for T in p.durations])
    free = solve(p).trajectory
    peak = np.abs(free(np.linspace(0, free.duration, 2000), 1)[:, 0]).max()
    lim = 0.8 * peak
    c = LinearConstraints(
        seg,
        tau,
        np.ones(len(seg), int),
        np.tile([1.0, 0, 0], (len(seg), 1)),
        np.full(len(seg), -lim),
        np.full(len(seg), lim),
    )
    cp = MinDerivativeProblem(p.waypoints, p.durations, 4, constraints=c)
    with pytest.raises(TrajoptError, match="closed-form"):
        solve(cp, "closed_form")
    a, b = solve(cp, "osqp"), solve(cp, "cvxpy")
    assert a.cost == pytest.approx(b.cost, rel=1e-5) and a.cost > solve(p).cost
    vx = np.abs(
        a.trajectory(
            np.concatenate([np.linspace(0, T, 20) for T in p.durations])
            + np.repeat(a.trajectory.breaks[:-1], 20),
            1,
        )[:, 0]
    )
    assert vx.max() <= lim * (1 + 1e-5)


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"waypoints": np.zeros((3, 2))}, r"waypoints: expected shape \(N, 3\)"),
        ({"durations": np.ones(3)}, r"durations: expected shape \(2,\)"),
        ({"durations": np.array([1.0, 0.0])}, r"durations\[1\]"),
        ({"order": 0}, "order"),
        ({"start_derivatives": np.zeros((2, 3))}, r"start_derivatives: expected shape \(3, 3\)"),
        ({"waypoints": np.array([[0, 0, 0], [1, np.inf, 0], [2, 0, 0]])}, r"finite \(row 1\)"),
        ({"waypoints": np.array([[0, 0, 0], [1, 0, 0], [2, np.nan, 0]])}, r"finite \(row 2\)"),
        ({"durations": np.array([1.0, np.nan])}, r"durations: values must be finite.*\[1\]"),
        ({"durations": np.array([np.inf, 1.0])}, r"durations: values must be finite.*\[0\]"),
        ({"durations": np.array([1.0, -2.0])}, r"durations\[1\] = -2.0"),
        ({"waypoints": [[0, 0, 0]], "durations": np.ones(0)}, "at least 2 points"),
        ({"order": True}, "order"),
        ({"order": 7}, "order"),
        ({"end_derivatives": np.zeros(3)}, r"end_derivatives: expected shape \(3, 3\)"),
    ],
)
def test_problem_checks_input_at_construction(kwargs, words):
    args = {
        "waypoints": np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0]], float),
        "durations": np.ones(2),
        **kwargs,
    }
    with pytest.raises(TrajoptError, match=words):
        MinDerivativeProblem(**args)
    with pytest.raises(TrajoptError, match="unknown backend"):
        solve(MinDerivativeProblem(np.array([[0, 0, 0], [1, 0, 0]], float), np.ones(1)), "gurobi")


@pytest.mark.parametrize("backend", ["osqp", "cvxpy", "clarabel"])
def test_an_infeasible_problem_is_a_solver_error_from_each_qp_backend(backend):
    """Position at the first waypoint bounded 1-2 m away from it (the waypoint itself is an
    equality): no trajectory exists, and each QP backend says so as a SolverError naming
    itself and its status, never an unchecked result. (The closed form takes no
    inequalities: it refuses them with a TrajoptError, tested above.)"""
    from quadlab.trajopt import SolverError

    p = random_problem(7, m=3, order=4)
    x0 = p.waypoints[0, 0]
    c = LinearConstraints(
        np.array([0]),
        np.array([0.0]),
        np.array([0]),
        np.array([[1.0, 0.0, 0.0]]),
        np.array([x0 + 1.0]),
        np.array([x0 + 2.0]),
    )
    bad = MinDerivativeProblem(p.waypoints, p.durations, 4, constraints=c)
    name = {"osqp": "OSQP", "cvxpy": "cvxpy", "clarabel": "Clarabel"}[backend]
    with pytest.raises(SolverError, match=rf"{name}.*(status|failed)") as info:
        solve(bad, backend)
    assert "\n" not in str(info.value)


def test_problem_and_solution_are_read_only_copies():
    """The problem copies its arrays (a caller's later change does not reach it) and makes
    them read-only, as do the solved trajectory's; the written-out constructors keep the
    frozen dataclasses' fields and refuse assignment."""
    import dataclasses

    w = np.array([[0, 0, 0], [1, 0, 0], [2, 1, 0]], float)
    t = np.ones(2)
    p = MinDerivativeProblem(w, t)
    w[1, 0], t[0] = 9.0, 5.0
    assert p.waypoints[1, 0] == 1.0 and p.durations[0] == 1.0
    assert not p.waypoints.flags.writeable and not p.durations.flags.writeable
    assert p.start_derivatives.shape == (3, 3) and not p.start_derivatives.any()
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.order = 3
    q = dataclasses.replace(p, durations=np.array([2.0, 1.0]))
    assert q.durations[0] == 2.0 and q.waypoints[1, 0] == 1.0
    sol = solve(p)
    assert [f.name for f in dataclasses.fields(sol)] == [
        "trajectory",
        "cost",
        "backend",
        "solve_time",
        "status",
    ]
    assert sol.backend == "closed_form" and sol.status == "solved" and sol.solve_time >= 0
    assert not sol.trajectory.coeffs.flags.writeable
    with pytest.raises(dataclasses.FrozenInstanceError):
        sol.cost = 0.0
    with pytest.raises(TrajoptError, match="backend"):
        solve(p, 3)
