"""The corridor problem solved by a penalty method (GCOPTER's, Wang et al., T-RO 2022):
the joins q and durations T are the unknowns, the pieces their MINCO minimum-snap
trajectory (``minco``), and every constraint a cubic penalty on the Bernstein coefficients
of the pieces' derivatives (on each half piece). A compiled kernel (``_penalty_kernel``)
gives the objective and its exact gradient in the coefficients (reverse mode by hand, tested
against casadi's automatic derivative), and MINCO's adjoint (``minco.MincoSystem.adjoint``,
one banded LU shared with the forward solve) carries it to the joins and durations.

The penalised objective, over pieces i with normalised coefficients q_i (Bernstein
coefficients of the k-th derivative P_k q_i / T_i^k, on each of ``SUBDIVISIONS`` halves):

    sum_i T_i + weight_snap * snap_i + w * sum max(v, 0)^3,

with v each constraint of ``problem``'s docstring as a ratio to its (``TIGHTENING``-
tightened) limit minus 1, the corridor's faces (less ``CORRIDOR_SLACK`` and the budget) in
units of 1 cm, and the budget's J_i and A_i the ``SMOOTH_MAX``-norms of |jerk|^2 and |a|^2
over the Bernstein coefficients of pieces i and i - 1 (square-rooted).
It is minimised under rising penalty weights (``WEIGHTS``) by one of two methods:

- ``lbfgsb`` (the default): scipy's L-BFGS-B with the joins bounded by the boxes' overlaps
  and the durations T = e^tau by the problem's bounds. 140-170 us an iteration on the lab's
  maps, of which the evaluation takes 45-105 us and L-BFGS-B's own steps the rest.
- ``compiled``: the whole solve compiled (``_lbfgs_kernel``: the evaluation and an L-BFGS
  with the Lewis-Overton line search), without bounds: the joins are free (the corridor
  penalties on both pieces' Bernstein coefficients keep them in the boxes' overlap;
  bounding them through a sine map onto the overlap, as GCOPTER does, left maze_2022_3 at
  3.04 s against 2.81 s free), T = T_min + e^tau, the upper bound checked on the result.
  20-80 us an iteration. Over the 34 maps of tests/regression (the flight-ready loop,
  report set) the whole loop took 26 s against L-BFGS-B's 33 s (one after the other on
  this 2-core machine, 2026-12-23; 17 s against 65 s before L-BFGS-B's rounds stopped at
  their stall stop), to flights of median ratio 1.000, mean +0.15 %, -7.7 % to +6.6 %.
  Not yet the default: four maps fly 2.5-6.6 % slower (maze_2024_2 +6.6 %, lab_maze_3
  +4.4 %, test_lab_1 +3.1 %, test_maze +2.5 %).

The penalties act on constraints tightened by ``TIGHTENING``, so what a finite weight leaves
of a violation falls inside the true constraints; the result is then checked against the
true ones on its Bernstein coefficients (the convex-hull property makes that exact for all
t), and a result that breaks one raises ``SolverError``: never an unchecked trajectory.
"""

from __future__ import annotations

import time

import numpy as np
from quadlab.trajopt.basis import control_point_matrix
from quadlab.trajopt.errors import SolverError, TrajoptError
from quadlab.trajopt.limits import GRAVITY
from quadlab.trajopt.spatiotemporal._lbfgs_kernel import evaluate, minimise, time_unmap
from quadlab.trajopt.spatiotemporal._penalty_kernel import corridor_penalty
from quadlab.trajopt.spatiotemporal.minco import DEGREE, MincoFactor, MincoSystem
from quadlab.trajopt.spatiotemporal.problem import CorridorProblem
from quadlab.trajopt.spatiotemporal.solution import CorridorSolution
from quadlab.trajopt.time_allocation import trapezoidal_times_within
from quadlab.trajopt.trajectory import PiecewisePolynomial

TIGHTENING = 0.01
"""Relative tightening of the limits in the penalties (the corridor's: ``CORRIDOR_SLACK``)."""
CORRIDOR_SLACK = 0.002
"""m the penalised corridor keeps inside the true one."""
WEIGHTS = (1e1, 1e3, 1e6)
"""Penalty weights of the continuation (each round starts from the last). Starting soft
lets the first round find the trajectory's shape before the penalties stiffen the problem:
against (1e3, 1e6) at the same 2000 iterations per weight, maze_2022_3 (19 pieces) solves
to 2.93 s instead of 3.10 s and pillar_forest (14) to 5.42 s instead of 5.62 s; maps of up
to 9 pieces converge to within 1 ms of the same durations."""
WARM_WEIGHTS = (1e3, 1e6)
"""The continuation's weights for a re-solve from given durations (the flight-ready loop's
arrival and tightening rounds): the shape is known, so the soft first weight, which would
only let the solution drift off it, is skipped. With the stall stop's rule of
``_scipy_lbfgsb`` this took the flight-ready loop (report set) from 107,593 to 73,880
iterations over the 34 maps of tests/regression and from 70,889 to 52,360 over the generated
mazes ``maps.generate.lab_maze(0..49)``, all still flight-ready, flights -2 % to +8 %
(median ratio 1.000, mean +0.3 % and +0.4 %; maze_2026_2 +8 %, its rounds take another
path: the round after one that lost control now passes at once, 15 cm to spare, its
arrival slowed by the arrival rule's floors, where it used to collide and so give the
budget a bracket to loosen in)."""
RESTART_GAIN = 1e-4
"""s: L-BFGS-B is restarted from its result while a restart lowers the objective by more."""
STALL_ITERATIONS = 100
"""A weight's round also stops when this many iterations lowered the objective by less than
STALL_GAIN."""
STALL_GAIN = 3e-4
"""s: the creep over STALL_ITERATIONS that ends a weight's round (0.3 ms of flight, with the
smoothness term: test_maze's third round creeps at 0.1-0.3 ms per 100 iterations from 1301
to 2992 of them for 5 ms; lab_maze_3 stops at 2677 iterations with 3.024 s, against 3.023 s
at 1e-4; maze_2022_3's creep, 1-2 ms per 100 iterations, goes on to the iteration cap)."""


class _StallStop:
    """L-BFGS-B's callback: StopIteration after STALL_ITERATIONS iterations that gained
    less than STALL_GAIN."""

    def __init__(self) -> None:
        self.values: list[float] = []
        self.stalled = False

    def __call__(self, intermediate_result: object) -> None:
        self.values.append(float(intermediate_result.fun))  # type: ignore[attr-defined]
        v = self.values
        if len(v) > STALL_ITERATIONS and v[-STALL_ITERATIONS - 1] - v[-1] < STALL_GAIN:
            self.stalled = True
            raise StopIteration


FTOL = 1e-9
"""L-BFGS-B's relative reduction of the objective (s) at which a weight's round stops."""
MEMORY = 20
"""L-BFGS-B's correction pairs (64 took 15-60 % fewer iterations on the lab's maps but as
long or longer: scipy's cost per iteration grows with it)."""
COMPILED_MEMORY = 40
"""The compiled L-BFGS's correction pairs (40: 15-40 % fewer iterations than 20 on the lab's
maps at the same durations)."""
GTOL = 1e-9
"""The compiled L-BFGS also stops when the gradient's norm is below this times max(1, |x|)."""
STATUS = (
    "converged (the objective stalled)",
    "converged (gradient)",
    "stopped at the iteration cap",
    "the line search failed",
)
"""What ``_lbfgs_kernel.minimise``'s status says."""
METHODS = ("lbfgsb", "compiled")
"""``solve_corridor``'s methods: scipy's L-BFGS-B (the default) or the compiled L-BFGS."""
SUBDIVISIONS = 2
"""Each piece's constraints hold on the Bernstein coefficients of this many equal halves
(tighter hulls than the whole piece's: 5-12 % shorter trajectories on the lab's maps)."""
SMOOTH_MAX = 4
"""The p of the p-norm that bounds a piece's largest |jerk|^2 and |a|^2 from above."""
MU = 0.0
"""The penalty's shape (``_penalty_kernel._phi``): 0, the cubic max(v, 0)^3. The smoothed
exact penalty (mu > 0) at one fixed weight stalled L-BFGS's line search on the lab's maps
(an abnormal stop after 2-400 iterations, 0.3-4 s longer flights at mu = 1e-2 and 1e-3,
weights 1e1-1e3); the cubic's continuation converges."""


def _points(k: int) -> np.ndarray:
    """(8 - k, 8): Bernstein coefficients of the k-th derivative (normalised time) from a
    degree-7 piece's normalised coefficients (``basis.control_point_matrix``)."""
    return control_point_matrix(DEGREE, k, SUBDIVISIONS)


def _corridor_slack(problem: CorridorProblem, i: int) -> np.ndarray:
    """(8, 1) CORRIDOR_SLACK per Bernstein coefficient of piece i, but none on the ones fixed
    at the start or goal (the problem checked those keep the budget)."""
    slack = np.full((_points(0).shape[0], 1), CORRIDOR_SLACK)
    if i == 0:
        slack[:4] = 0.0
    if i == problem.pieces - 1:
        slack[-4:] = 0.0
    return slack


def _kept(problem: CorridorProblem, i: int) -> np.ndarray:
    """(rows, 1) 1 where piece i's Bernstein coefficient keeps the budget, 0 on the ones
    fixed at the start: the vehicle waits there at rest, with no tracking error to keep
    room for (the goal's keep it: the overshoot after arriving is where it errs)."""
    kept = np.ones((_points(0).shape[0], 1))
    if i == 0:
        kept[:4] = 0.0
    return kept


def _initial(
    problem: CorridorProblem, joins: np.ndarray | None, durations: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(joins (S-1, 3), durations (S,)) to start from: the given joins (clipped into the
    overlaps) or the overlaps' centres; the given durations or 1.5x trapezoidal times at
    the limits' speed and acceleration (clipped into the problem's bounds)."""
    lo, hi = problem.overlaps
    q = 0.5 * (lo + hi) if joins is None else np.clip(joins, lo, hi)
    if durations is None:
        wps = np.vstack([problem.start, q, problem.goal])
        T = 1.5 * trapezoidal_times_within(wps, problem.limits)
    else:
        T = np.asarray(durations, dtype=float)
        if T.shape != (problem.pieces,) or not np.all(np.isfinite(T)):
            raise TrajoptError(
                f"durations: expected {problem.pieces} finite values, got shape {T.shape}"
            )
    return q, np.clip(T, *problem.duration_bounds)


def _kernel_constants(problem: CorridorProblem) -> tuple:
    """The penalty kernel's constant arguments after (c, T): derivative maps, penalised box
    faces, budget parts and tightened limits (``_penalty_kernel``)."""
    p = problem
    S = p.pieces
    lim = p.limits
    bd = p.budget
    tight = 1 - TIGHTENING
    limits = np.array(
        [
            lim.max_speed * tight,
            lim.thrust_accel * tight,
            np.tan(lim.max_tilt) ** 2 * tight,
            p.vertical_floor / tight,
            lim.max_body_rate * p.vertical_floor * tight,
            GRAVITY,
        ]
    )
    rows = _points(0).shape[0]
    slack = np.stack([_corridor_slack(p, i)[:, 0] for i in range(S)])[:, :, None]
    lo = np.ascontiguousarray(np.broadcast_to(p.boxes[:, None, 0::2], (S, rows, 3)) + slack)
    hi = np.ascontiguousarray(np.broadcast_to(p.boxes[:, None, 1::2], (S, rows, 3)) - slack)
    kept = np.stack([_kept(p, i)[:, 0] for i in range(S)]) * (1 + TIGHTENING)
    maps = tuple(np.ascontiguousarray(_points(k)) for k in range(4))
    return (
        *maps,
        lo,
        hi,
        kept,
        bd.extras(S),
        bd.scales(S),
        float(bd.floor),
        float(bd.jerk_gain),
        float(bd.accel_gain),
        limits,
        float(p.weight),
    )


DEFAULT_METHOD = "lbfgsb"
"""The method ``solve_corridor`` uses unless told (see the module's docstring for why)."""


def solve_corridor(
    problem: CorridorProblem,
    *,
    joins: np.ndarray | None = None,
    durations: np.ndarray | None = None,
    max_iterations: int = 6000,
    method: str | None = None,
    weights: tuple[float, ...] | None = None,
) -> CorridorSolution:
    """Solve ``problem`` (see the module's docstring).

    Args:
        problem: the CorridorProblem.
        joins: (S - 1, 3) joins to start from (e.g. ``corridor.grow_corridor``'s), or None
            for the overlaps' centres.
        durations: (S,) durations to start from (e.g. a previous solution's), s, or None
            for 1.5x trapezoidal times.
        max_iterations: iterations per penalty weight (L-BFGS-B's over its restarts); a
            weight's round also ends after STALL_ITERATIONS that gained less than
            STALL_GAIN, so only maps still gaining reach the cap. The cap bounds the
            time; only maze_2022_3 (19 pieces, 8 of them in nearly equal boxes along one
            diagonal) reaches it with ``lbfgsb``, still gaining about 10 ms of flight per
            100 iterations at 4000: 2.918 s at 4000 in about 1 s, 2.800-2.854 s at
            5000-7000, 2.80-2.90 s up to 12000 (the flight-ready loop's first rounds,
            report set). Maps of up to 9 pieces (the 50 generated mazes, the lab legs)
            stop before 2000. Where the stall stop ends the rounds, a rounding change
            moves the optimiser's path and the result by up to 1.5 % (maze_2022_3: 2.916 s
            with numpy's small products in the kernel, 2.962 s with its loops, at 2000).
        method: one of METHODS (see the module's docstring).
        weights: the penalty weights of the continuation, rising (default WEIGHTS from
            cold, WARM_WEIGHTS when ``durations`` are given).

    Raises:
        SolverError: the optimiser failed or diverged, a duration left its bound, or the
            result breaks a constraint (which one, where).
        TrajoptError: an unknown method.
    """
    t0 = time.perf_counter()
    p = problem
    S = p.pieces
    constants = _kernel_constants(p)
    q0, T0 = _initial(p, joins, durations)
    method = method or DEFAULT_METHOD
    weights = _checked_weights(
        (WEIGHTS if durations is None else WARM_WEIGHTS) if weights is None else weights
    )
    if method == "lbfgsb":
        T, c, f, iterations, converged, message = _scipy_lbfgsb(
            p, q0, T0, constants, max_iterations, weights
        )
    elif method == "compiled":
        T, c, f, iterations, converged, message = _compiled_lbfgs(
            p, q0, T0, constants, max_iterations, weights
        )
    else:
        raise TrajoptError(f"unknown corridor method {method!r} (expected one of {METHODS})")
    c = c.reshape(S, DEGREE + 1, 3)
    traj, budget = _dilated(p, T, c, constants, 1.0)
    check = check_solution(p, traj, budget)
    dilation = 1.0
    if check:
        dilation = _least_dilation(p, T, c, constants, MAX_DILATION)
        if dilation is None:
            raise SolverError(
                f"the corridor problem did not converge to a feasible trajectory: {check}"
            )
        traj, budget = _dilated(p, T, c, constants, dilation)
    jb, ab = _bounds(traj)
    if dilation > 1.0:
        message += f"; slowed uniformly by {(dilation - 1) * 100:.2f} % into the limits ({check})"
    return CorridorSolution(
        traj,
        T * dilation,
        budget,
        jb,
        ab,
        float(f),
        iterations,
        time.perf_counter() - t0,
        converged,
        message,
        dilation,
    )


def _checked_weights(weights: object) -> tuple[float, ...]:
    """``weights`` as a tuple of floats, or TrajoptError: one or more finite positive
    penalty weights, rising."""
    try:
        w = np.asarray(weights, dtype=float)
    except (TypeError, ValueError):
        w = np.array([np.nan])
    if (
        w.ndim != 1
        or w.size == 0
        or not np.all(np.isfinite(w) & (w > 0))
        or np.any(np.diff(w) <= 0)
    ):
        raise TrajoptError(
            f"weights: expected one or more finite positive penalty weights, rising; got {weights!r}"
        )
    return tuple(float(x) for x in w)


def _scipy_lbfgsb(
    p: CorridorProblem,
    q0: np.ndarray,
    T0: np.ndarray,
    constants: tuple,
    max_iterations: int,
    weights: tuple[float, ...],
) -> tuple[np.ndarray, np.ndarray, float, int, bool, str]:
    """(T, c (8S, 3), objective, iterations, converged, message): scipy's L-BFGS-B with the
    joins bounded by the boxes' overlaps and T = e^tau bounded by the problem's bounds,
    weight by weight: restarted while its own relative test stopped it and the restart
    gained, ended by ``_StallStop``."""
    from scipy.optimize import minimize

    S = p.pieces
    nq = 3 * (S - 1)
    minco = MincoSystem(S)

    def unpack(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, MincoFactor]:
        q = x[:nq].reshape(S - 1, 3, order="F")
        T = np.exp(x[nq:])  # durations as T = e^tau: L-BFGS-B then steps in relative time
        factor = minco.factor(T)
        return T, minco.coefficients(T, p.start, q, p.goal, factor), factor

    x = np.concatenate([q0.ravel(order="F"), np.log(T0)])
    lo, hi = p.overlaps
    bounds = [(a, b) for a, b in zip(lo.ravel(order="F"), hi.ravel(order="F"), strict=True)]
    Tlo, Thi = p.duration_bounds
    bounds += list(zip(np.log(Tlo), np.log(Thi), strict=True))
    iterations = 0
    for weight in weights:

        def fun(xx: np.ndarray, weight: float = weight) -> tuple[float, np.ndarray]:
            T, c, factor = unpack(xx)
            if not np.all(np.isfinite(c)):
                return np.inf, np.zeros_like(xx)
            f, gc, gT, _ = corridor_penalty(c, T, *constants, weight, SMOOTH_MAX, MU)
            gq, gT_implicit = minco.adjoint(T, c, gc, factor)
            gT = gT + gT_implicit
            return float(f), np.concatenate([gq.ravel(order="F"), gT * T])

        left = max_iterations
        previous = np.inf
        while left > 0:
            stall = _StallStop()
            res = minimize(
                fun,
                x,
                jac=True,
                method="L-BFGS-B",
                bounds=bounds,
                callback=stall,
                options={"maxiter": left, "maxcor": MEMORY, "ftol": FTOL, "gtol": 1e-7},
            )
            if not np.all(np.isfinite(res.x)):
                raise SolverError(f"the corridor problem diverged (L-BFGS-B: {res.message})")
            x = res.x
            iterations += int(res.nit)
            left -= max(int(res.nit), 1)
            # L-BFGS-B's relative test stops early while a large penalty still dominates
            # f; a restart (fresh memory) goes on until it gains less than RESTART_GAIN.
            # A run the stall stop ended has converged by that rule: restarting it (as
            # before 2026-12-23) only crept on, 101 iterations a restart for 0.1-0.3 ms
            # (test_maze's first weight: 573 iterations, then eight restarts for 1.4 ms)
            if stall.stalled or previous - float(res.fun) < RESTART_GAIN:
                break
            previous = float(res.fun)
    T, c, _ = unpack(x)
    return T, c, float(res.fun), iterations, bool(res.success), str(res.message)


LIFT = 0.2
"""The compiled solve starts every duration at least this share of itself above its floor:
T = T_min + e^tau cannot leave a floor it starts on (test_forest's tightened rounds, warm
from durations at their floors, crept 7000-10000 iterations to 2-13 % longer trajectories;
lifted 20 % they reach L-BFGS-B's within 0.1 %)."""


def _compiled_lbfgs(
    p: CorridorProblem,
    q0: np.ndarray,
    T0: np.ndarray,
    constants: tuple,
    max_iterations: int,
    weights: tuple[float, ...],
) -> tuple[np.ndarray, np.ndarray, float, int, bool, str]:
    """(T, c (8S, 3), objective, iterations, converged, message): the compiled L-BFGS
    (``_lbfgs_kernel``) in unbounded variables, stopped by STALL_ITERATIONS / STALL_GAIN,
    weight by weight."""
    S = p.pieces
    mi, mk = MincoSystem(S).kernel_arrays()
    start = np.ascontiguousarray(p.start, dtype=float)
    goal = np.ascontiguousarray(p.goal, dtype=float)
    tmin = np.ascontiguousarray(p.duration_bounds[0], dtype=float)
    tau0 = [time_unmap(max(float(t - m), LIFT * float(t))) for t, m in zip(T0, tmin, strict=True)]
    x = np.concatenate([q0.ravel(order="F"), tau0])
    iterations = 0
    status = 2
    for weight in weights:
        x, f, its, _, status = minimise(
            x, S, start, goal, tmin, mi, mk, constants, weight, MU, COMPILED_MEMORY,
            max_iterations, STALL_ITERATIONS, STALL_GAIN, GTOL,
        )  # fmt: skip
        iterations += int(its)
        if not np.all(np.isfinite(x)) or not np.isfinite(f):
            raise SolverError("the corridor problem diverged (L-BFGS: not finite)")
    f, _, c, T = evaluate(x, S, start, goal, tmin, mi, mk, constants, weights[-1], MU)
    if np.any(T > p.duration_bounds[1]):
        i = int(np.argmax(T - p.duration_bounds[1]))
        raise SolverError(
            f"the corridor problem did not converge to a feasible trajectory: piece {i} "
            f"takes {T[i]:.3g} s, beyond its {p.duration_bounds[1][i]:.3g} s bound"
        )
    return T, c, float(f), iterations, status in (0, 1), STATUS[status]


MAX_DILATION = 1.2
"""The most a result that breaks a dynamic limit is slowed uniformly to keep it
(``_least_dilation``); beyond, the solve failed and says so."""


def _dilated(
    problem: CorridorProblem, T: np.ndarray, c: np.ndarray, constants: tuple, f: float
) -> tuple[PiecewisePolynomial, np.ndarray]:
    """The pieces (real-time coefficients c (S, 8, 3), durations T (S,) s) flown f times
    slower, p(t / f), and the tracking budget (S,) m they then keep (``corridor_penalty``)."""
    k = np.arange(DEGREE + 1, dtype=float)
    cf = np.ascontiguousarray(c / f ** k[None, :, None])
    Tf = T * f
    coeffs = np.zeros((problem.pieces, DEGREE + 1, 4))
    coeffs[:, :, :3] = cf
    traj = PiecewisePolynomial(np.concatenate([[0.0], np.cumsum(Tf)]), coeffs)
    budget = corridor_penalty(cf.reshape(-1, 3), Tf, *constants, 0.0, SMOOTH_MAX, MU)[3]
    return traj, budget


def _least_dilation(
    problem: CorridorProblem, T: np.ndarray, c: np.ndarray, constants: tuple, most: float
) -> float | None:
    """The least uniform slow-down f in (1, most] (to 1e-4) under which the pieces keep
    every constraint of ``check_solution`` and the problem's duration bounds, or None. Slowing by f scales velocity by
    1/f, acceleration by 1/f^2 and jerk by 1/f^3: the thrust a + g moves along the segment
    towards g, which lies inside the thrust ball, the tilt cone and above the vertical-thrust
    floor, and each of these sets is convex, so once a slower flight keeps them every slower
    one does; speed, jerk and the budget (which grows with |jerk| and |a|) only shrink, and
    the geometry stays. Feasibility is monotone in f, so bisection finds the least f. A
    penalty method stops with what its finite weight leaves of a violation; this keeps the
    result within the limits by construction, where a last-digit change in the libraries
    under it would otherwise turn 1 % of excess into a failure."""

    def feasible(f: float) -> bool:
        return not check_solution(problem, *_dilated(problem, T, c, constants, f))

    lo, hi = 1.0, min(most, float(np.min(problem.duration_bounds[1] / T)))
    if hi <= lo or not feasible(hi):
        return None
    while hi - lo > 1e-4:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if feasible(mid) else (mid, hi)
    return hi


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
        e = budget[i] * _kept(problem, i)
        out = max(np.max(box[0::2] + e - bern[i]), np.max(bern[i] - box[1::2] + e))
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
