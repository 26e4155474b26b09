"""The spatial-temporal corridor optimiser: its basis and MINCO map against independent
computations, its problem's checks, and solved trajectories re-checked by the margin rule."""

from __future__ import annotations

import itertools
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from quadlab.maps import load_world
from quadlab.planners import plan
from quadlab.trajopt import SolverError, TrajoptError
from quadlab.trajopt.basis import control_point_matrix
from quadlab.trajopt.corridor import grow_corridor
from quadlab.trajopt.limits import DynamicLimits, check_limits
from quadlab.trajopt.phase_plane import phase_plane_bound
from quadlab.trajopt.qp.problem import MinDerivativeProblem
from quadlab.trajopt.qp.solve import solve
from quadlab.trajopt.spatiotemporal import (
    CorridorProblem,
    TrackingBudget,
    check_solution,
    solve_corridor,
)
from quadlab.trajopt.spatiotemporal.minco import MincoSystem
from quadlab.trajopt.verify import verify_trajectory

LIMITS = DynamicLimits(thrust_fraction=0.8, max_tilt=1.047, max_speed=6.0, max_body_rate=30.0)


@settings(max_examples=60, deadline=None)
@given(
    st.integers(1, 9).flatmap(
        lambda d: st.tuples(st.just(d), st.integers(0, d), st.integers(1, 4))
    ),
    st.integers(0, 2**31 - 1),
)
def test_control_points_hold_the_derivative_between_samples(shape, seed):
    # the convex-hull property: on each sub-interval the k-th derivative stays within the
    # range of its rows (1e-9 relative), and the first and last rows are its end values
    degree, k, pieces = shape
    q = np.random.default_rng(seed).normal(size=degree + 1)
    rows = control_point_matrix(degree, k, pieces) @ q
    dq = np.polynomial.polynomial.polyder(q, k) if k else q
    n = degree - k + 1
    tol = 1e-9 * (1 + np.abs(rows).max())
    for j in range(pieces):
        s = np.linspace(j / pieces, (j + 1) / pieces, 200)
        v = np.polynomial.polynomial.polyval(s, dq)
        cp = rows[j * n : (j + 1) * n]
        assert v.min() >= cp.min() - tol and v.max() <= cp.max() + tol
    assert rows[0] == pytest.approx(np.polynomial.polynomial.polyval(0.0, dq), abs=tol)
    assert rows[-1] == pytest.approx(np.polynomial.polynomial.polyval(1.0, dq), abs=tol)


@pytest.mark.parametrize("seed", range(4))
def test_minco_is_the_qp_layers_minimum_snap(seed):
    # the MINCO system's solution is the unique minimum-snap trajectory through the joins:
    # the QP layer's closed form gives the same coefficients (1e-7 m s^-n)
    rng = np.random.default_rng(seed)
    S = int(rng.integers(1, 7))
    wps = np.cumsum(rng.normal(size=(S + 1, 3)), axis=0)
    times = rng.uniform(0.3, 2.0, S)
    ref = solve(MinDerivativeProblem(wps, times, 4)).trajectory.coeffs[:, :, :3]
    minco = MincoSystem(S)
    c = minco.coefficients(times, wps[0], wps[1:-1], wps[-1]).reshape(S, 8, 3)
    np.testing.assert_allclose(c, ref, atol=1e-7 * max(1.0, np.abs(ref).max()))
    # the banded solve is the dense system's solution
    dense = np.linalg.solve(minco.matrix(times), minco.rhs(wps[0], wps[1:-1], wps[-1]))
    np.testing.assert_allclose(c.reshape(-1, 3), dense, atol=1e-9 * max(1.0, np.abs(ref).max()))


@settings(max_examples=25, deadline=None)
@given(st.integers(1, 8), st.integers(0, 2**31 - 1))
def test_minco_adjoint_is_the_gradient(S, seed):
    # J(q, T) = sum(W * c(q, T)) for a random W: the adjoint's gradient against central
    # finite differences (step 1e-6; agreement 1e-5 relative to the gradient's size)
    rng = np.random.default_rng(seed)
    minco = MincoSystem(S)
    start, goal = rng.normal(size=3), rng.normal(size=3)
    q = rng.normal(size=(S - 1, 3))
    T = rng.uniform(0.3, 1.5, S)
    W = rng.normal(size=(8 * S, 3))

    def J(q: np.ndarray, T: np.ndarray) -> float:
        return float(np.sum(W * minco.coefficients(T, start, q, goal)))

    gq, gT = minco.adjoint(T, minco.coefficients(T, start, q, goal), W)
    h = 1e-6
    fd_T = np.array([(J(q, T + h * e) - J(q, T - h * e)) / (2 * h) for e in np.eye(S)])
    fd_q = np.zeros_like(q)
    for idx in np.ndindex(q.shape):
        d = np.zeros_like(q)
        d[idx] = h
        fd_q[idx] = (J(q + d, T) - J(q - d, T)) / (2 * h)
    scale = max(1.0, np.abs(fd_T).max(), np.abs(fd_q).max() if q.size else 0.0)
    np.testing.assert_allclose(gT, fd_T, atol=1e-5 * scale)
    np.testing.assert_allclose(gq, fd_q, atol=1e-5 * scale)


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 31), st.floats(0.05, 5.0), st.integers(0, 2**31 - 1))
def test_the_compiled_banded_lu_solves_as_lapack_does(S, spread, seed):
    # the compiled LU (LAPACK's dgbtf2 algorithm, _minco_kernel) against scipy's LAPACK
    # dgbtrf/dgbtrs on M(T) with durations spread over [0.05, 5] s: both ways, solutions
    # agree to 1e-8 of their size (M(T)'s powers up to T^7 make it ill-conditioned; FMA in
    # LAPACK's BLAS can break near-ties in the pivot search differently, so the pivots may
    # differ) and the residual is at rounding level (1e-13 of |M| |x|)
    from scipy.linalg import lapack

    rng = np.random.default_rng(seed)
    minco = MincoSystem(S)
    T = np.exp(rng.uniform(np.log(0.05), np.log(0.05 + spread), S))
    M = minco.matrix(T)
    ab = np.zeros((2 * minco._lower + minco._upper + 1, 8 * S))
    ab.flat[minco._band_flat] = M[minco._rows, minco._cols]
    lu, piv, info = lapack.dgbtrf(ab, minco._lower, minco._upper)
    assert info == 0
    f = minco.factor(T)
    b = rng.normal(size=(8 * S, 3))
    for trans, A in ((0, M), (1, M.T)):
        ref, _ = lapack.dgbtrs(lu, minco._lower, minco._upper, b, piv, trans=trans)
        x = minco._solve(f, b, trans)
        np.testing.assert_allclose(x, ref, atol=1e-8 * np.abs(ref).max())
        assert np.abs(A @ x - b).max() <= 1e-13 * np.abs(A).max() * np.abs(x).max() * 8 * S


def test_minco_rejects_a_bad_piece_count():
    with pytest.raises(TrajoptError, match="pieces >= 1"):
        MincoSystem(0)
    with pytest.raises(TrajoptError, match="expected 3 durations"):
        MincoSystem(3).factor(np.ones(2))


def _lab_problem(budget: TrackingBudget | None = None, world: str = "window_wall"):
    w = load_world(world)
    path = plan(w, margin=0.30, shortcut=True).path
    joins, boxes = grow_corridor(w, path, 0.25)
    return w, joins, CorridorProblem(boxes, w.start, w.goal, LIMITS, budget or TrackingBudget())


def test_a_solved_corridor_trajectory_keeps_every_constraint_for_all_t():
    w, joins, problem = _lab_problem()
    sol = solve_corridor(problem, joins=joins)
    traj = sol.trajectory
    assert check_solution(problem, traj, sol.budget) == ""
    # independent checks: the margin rule (samples <= 1 cm apart, 2 cm walls cannot slip
    # between them) and the dense limit check
    assert verify_trajectory(w, traj, 0.25).ok
    assert check_limits(traj, LIMITS).ok
    np.testing.assert_allclose(traj.evaluate(0.0), w.start, atol=1e-9)
    np.testing.assert_allclose(traj.evaluate(traj.duration), w.goal, atol=1e-9)
    for k in (1, 2, 3):
        assert np.abs(traj.evaluate(np.array([0.0, traj.duration]), k)).max() < 1e-6
    # no trajectory along its own path beats that path's time-optimal bound (exact thrust
    # ball), and the optimiser is not far from it
    bound = phase_plane_bound(traj, LIMITS.thrust_accel)
    assert bound <= traj.duration <= 2.5 * bound
    assert traj.num_segments == problem.pieces <= 31


def test_the_budget_is_kept_from_obstacles_too():
    # 5 cm of budget floor: every box keeps 0.25 m, so the trajectory keeps 0.30 m
    # (a point d inside a box is >= margin + d from anything the box keeps the margin from)
    w, joins, problem = _lab_problem(TrackingBudget(floor=0.05))
    sol = solve_corridor(problem, joins=joins)
    assert sol.budget.min() >= 0.05 - 1e-12
    assert verify_trajectory(w, sol.trajectory, 0.30).ok


def test_least_durations_bound_their_pieces():
    # the last piece asked for 1.5x its free optimum gets at least that, the others at
    # least the problem's min_duration, every constraint still holds, and the bound costs
    # time (the bounded problem's optimum cannot beat the free one's by more than the
    # solver's tolerance on it, 1 %)
    _, joins, problem = _lab_problem()
    free = solve_corridor(problem, joins=joins)
    floors = np.zeros(problem.pieces)
    floors[-1] = 1.5 * free.durations[-1]
    slow = replace(problem, min_durations=tuple(floors))
    lo, hi = slow.duration_bounds
    np.testing.assert_allclose(lo, np.maximum(floors, problem.min_duration))
    np.testing.assert_allclose(hi, problem.max_duration)
    sol = solve_corridor(slow, joins=joins, durations=free.durations)
    assert sol.durations[-1] >= floors[-1] * (1 - 1e-12)
    assert np.all(sol.durations >= problem.min_duration * (1 - 1e-12))
    assert check_solution(slow, sol.trajectory, sol.budget) == ""
    assert sol.trajectory.duration >= 0.99 * free.trajectory.duration


def _weight_runs(monkeypatch) -> list[tuple[float, bool]]:
    """Records (weight, ended by the stall stop) of each L-BFGS-B run of the next solves."""
    import scipy.optimize

    runs: list[tuple[float, bool]] = []
    minimize = scipy.optimize.minimize

    def recorded(fun, *args, **kwargs):
        res = minimize(fun, *args, **kwargs)
        runs.append((fun.__defaults__[0], kwargs["callback"].stalled))
        return res

    monkeypatch.setattr(scipy.optimize, "minimize", recorded)
    return runs


def test_a_weights_round_ends_where_the_stall_stop_ends_it(monkeypatch):
    # L-BFGS-B is restarted only after its own relative test: a run that the stall stop
    # ended (STALL_ITERATIONS that gained less than STALL_GAIN) is the weight's last, so
    # no weight has a run after a stalled one; the weights run in their order
    from quadlab.trajopt.spatiotemporal.lbfgs_backend import WEIGHTS

    runs = _weight_runs(monkeypatch)
    _, joins, problem = _lab_problem(world="lab_maze_3")
    solve_corridor(problem, joins=joins)
    weights = [w for w, _ in runs]
    assert sorted(set(weights)) == list(WEIGHTS) and weights == sorted(weights)
    assert any(stalled for _, stalled in runs)  # the rule is exercised
    for (w, stalled), (w_next, _) in itertools.pairwise(runs):
        assert not stalled or w_next > w


def test_a_warm_re_solve_starts_at_the_warm_weights(monkeypatch):
    # from given durations the continuation skips the soft first weight (WARM_WEIGHTS); a
    # re-solve of the solved problem from its own solution stays within 0.5 % of its time
    # in fewer iterations than the cold solve; weights= overrides either default
    from quadlab.trajopt.spatiotemporal.lbfgs_backend import WARM_WEIGHTS, WEIGHTS

    runs = _weight_runs(monkeypatch)
    _, joins, problem = _lab_problem(world="lab_maze_3")
    cold = solve_corridor(problem, joins=joins)
    assert {w for w, _ in runs} == set(WEIGHTS)
    runs.clear()
    warm = solve_corridor(problem, joins=cold.trajectory.joins, durations=cold.durations)
    assert {w for w, _ in runs} == set(WARM_WEIGHTS) and WEIGHTS[0] not in WARM_WEIGHTS
    assert warm.iterations < cold.iterations
    assert warm.trajectory.duration == pytest.approx(cold.trajectory.duration, rel=5e-3)
    runs.clear()
    solve_corridor(problem, joins=joins, durations=cold.durations, weights=(1e6,))
    assert {w for w, _ in runs} == {1e6}


@pytest.mark.parametrize("weights", [(), (1e3, 1e1), (-1.0,), (np.inf,), ("soft",), ((1, 2),)])
def test_bad_penalty_weights_are_named(weights):
    _, joins, problem = _lab_problem()
    with pytest.raises(TrajoptError, match="weights: expected one or more finite positive"):
        solve_corridor(problem, joins=joins, weights=weights)


def test_a_result_past_a_dynamic_limit_is_slowed_uniformly_into_it():
    """A penalty method leaves a finite weight's remnant of a violation; the solver slows
    such a result uniformly by the least factor that keeps every limit (feasibility is
    monotone in the factor, so bisection finds it to 1e-4). The solution flown 8 % faster
    breaks its limits; the repair slows it back by at most 8 % (its own feasible speed), to
    a trajectory check_solution accepts, while 2e-4 less slow-down still breaks one."""
    from quadlab.trajopt.spatiotemporal.lbfgs_backend import (
        _dilated,
        _kernel_constants,
        _least_dilation,
    )

    _, joins, problem = _lab_problem()
    sol = solve_corridor(problem, joins=joins)
    constants = _kernel_constants(problem)
    T = sol.durations
    c = sol.trajectory.coeffs[:, :, :3]
    fast_T, fast_c = T / 1.08, c * 1.08 ** np.arange(8)[None, :, None]
    assert check_solution(problem, *_dilated(problem, fast_T, fast_c, constants, 1.0))
    f = _least_dilation(problem, fast_T, fast_c, constants, 1.2)
    assert f is not None and 1.0 < f <= 1.08 + 1e-4
    assert check_solution(problem, *_dilated(problem, fast_T, fast_c, constants, f)) == ""
    assert check_solution(problem, *_dilated(problem, fast_T, fast_c, constants, f - 2e-4))
    # a cap below the need, or duration bounds that leave no room, refuse it
    assert _least_dilation(problem, fast_T, fast_c, constants, 1.0 + (f - 1) / 2) is None
    short = replace(problem, max_duration=float(fast_T.max()) * 1.0001)
    assert _least_dilation(short, fast_T, fast_c, constants, 1.2) is None


def test_an_infeasible_problem_is_a_solver_error_not_a_trajectory():
    # pieces at most 0.05 s long cannot cross the room within the limits
    w, joins, problem = _lab_problem()
    tight = CorridorProblem(
        problem.boxes, w.start, w.goal, LIMITS, max_duration=0.05, min_duration=0.01
    )
    with pytest.raises(SolverError, match="did not converge to a feasible trajectory: piece"):
        solve_corridor(tight, joins=joins, max_iterations=200)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"boxes": np.zeros((2, 5))}, r"boxes: expected shape \(S, 6\)"),
        (
            {"boxes": np.array([[0, 1, 0, 1, 0, 1], [2, 3, 2, 3, 2, 3.0]])},
            "boxes 0 and 1 do not overlap",
        ),
        ({"start": [np.nan, 0, 0]}, "start: expected a finite"),
        (
            {"budget": TrackingBudget(floor=0.6)},
            r"box 0 .* thin: it cannot keep the tracking budget's 0\.600 m",
        ),
        (
            {"goal": [1.99, 0.5, 0.5], "budget": TrackingBudget(floor=0.05)},
            r"the goal \[1\.99, 0\.5, 0\.5\] is 0\.010 m from its corridor box's face",
        ),
        (
            {"start": [-0.01, 0.5, 0.5]},
            r"the start \[-0\.01, 0\.5, 0\.5\] is -0\.010 m from its corridor box's face",
        ),
        (
            {"budget": TrackingBudget(extra=(0.1,))},
            "budget.extra has 1 values for a corridor of 2 boxes",
        ),
        ({"weight": -1.0}, "weight must be >= 0"),
        ({"min_durations": (0.1,)}, r"min_durations: expected 2 finite values"),
        ({"min_durations": (0.1, 30.0)}, r"below max_duration \(20 s\), got \[0\.1, 30\.0\]"),
    ],
)
def test_bad_problems_are_named(change, message):
    kw = {
        "boxes": np.array([[0, 1, 0, 1, 0, 1], [0.5, 2, 0, 1, 0, 1.0]]),
        "start": [0.5, 0.5, 0.5],
        "goal": [1.5, 0.5, 0.5],
    }
    kw.update(change)
    with pytest.raises(TrajoptError, match=message):
        CorridorProblem(**kw)


@pytest.mark.parametrize(
    "bad", [{"floor": -0.1}, {"jerk_gain": float("nan")}, {"extra": (0.1, -1)}]
)
def test_bad_budgets_are_named(bad):
    with pytest.raises(TrajoptError, match="budget"):
        TrackingBudget(**bad)
