"""Flight-ready trajectories: optimised against a tracking budget, then certified, and the
budget tightened where a certificate fails (issue 14).

One round: the corridor optimiser (``trajopt.spatiotemporal``) solves the trajectory that
keeps the budget e_i = floor + extra_i + scale_i (jerk_gain J_i + accel_gain A_i) from every
face of its corridor (which keeps the margin from every obstacle and lies in the room); the
scenario set (``control.scenarios``) flies it. The budget starts from the calibrated one of
the set's first setup (``control.budgets``: the primary controller, as the command line
names quadlab's first): starting from the envelope of all would let the loosest one
(RotorPy's SE3Control, whose envelope is set by its saturated flights, 10x the others') slow
every piece of every map, where the rounds slow only the pieces where its flights fall
short (test_maze across report and rotorpy: 6.2 s from report's budget, 9.1 s from the
envelope of both). Each flown sample is attributed to the piece
of its nearest reference point; a piece whose samples miss the margin or the room by s m
is asked for s + TIGHTEN_STEP more budget (through its gain factor, so the optimiser keeps
further from the faces or slows it, or its extra where the budget has no gain part); a
flight that lost control lowers the tilt limit by TILT_BACKOFF; and the problem is solved
again from the last joins. A step asks a short piece for its whole shortfall although
the slower flight then errs less, so the first round that passes after a tightened one can
keep centimetres to spare; up to ``refinements`` more rounds then loosen the budget back
towards the last one that failed (regula falsi on the worst flight's slack, ``_refined``)
and the fastest certified round is returned. Before the set flies a round's solution,
its nominal flight (the set's first loop, as ``quadlab fly`` flies it) is flown alone: when
that is still farther than GOAL_TOLERANCE from the trajectory's end after the end, and so
is timed by its late settling, the solution is solved again with its arrival slowed (the
arrival rule, ``arrival_floor``; at most ARRIVAL_ROUNDS solves in all, the least durations
kept by the later rounds), and the set certifies that. After
at most ``rounds`` rounds the trajectory is flight-ready (every scenario keeps the margin,
stays in the room and reaches the goal) or ``NotFlightReadyError`` names the worst
scenario: never an uncertified trajectory. It says so at once when tightening cannot help:
a scenario fails without falling short anywhere (it does not settle at the goal), or two
rounds in a row bring neither fewer failing scenarios nor a worst miss 1 mm smaller (the
most a flown sample missed the margin or the room by; e.g. a hover at the goal that sags
closer than the margin).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np
from quadlab.control.batch import simulate_batch
from quadlab.control.budgets import budget_for
from quadlab.control.hover import hover_range
from quadlab.control.scenarios import Certificate, ScenarioResult, ScenarioSpec, certify
from quadlab.control.simulator import GOAL_TOLERANCE, FlightLog
from quadlab.control.vehicle import CRAZYFLIE, VehicleParams
from quadlab.maps import NoSolutionError, World
from quadlab.planners import NoPathError, PlanningError, PlanResult, plan
from quadlab.planners.endpoints import hover_clearance, hover_point
from quadlab.trajopt import SolverError, TrajoptError
from quadlab.trajopt.corridor import grow_corridor, with_end_boxes
from quadlab.trajopt.limits import DynamicLimits
from quadlab.trajopt.spatiotemporal import (
    CorridorProblem,
    CorridorSolution,
    TrackingBudget,
    solve_corridor,
)
from quadlab.trajopt.trajectory import PiecewisePolynomial

TIGHTEN_STEP = 0.01
"""m added beyond a piece's measured shortfall when its budget is tightened."""
GUIDE_WIDENING = (0.10, 0.05, 0.0)
"""m the guide path keeps beyond the corridor's margin, tried in order (a path with room
to spare gives few large boxes; ``trajopt.corridor.grow_corridor``)."""


HOVER_ALLOWANCE = 0.005
"""m the goal's hover keeps beyond the margin for what the hover model
(``control.hover``) leaves out: gusts of 0.3 m/s and 2 mm of noise took maze_2022_2's
hovers up to 2 mm closer than the model's sag. The shift is kept as small as that allows:
the trajectory ends that much away from the goal asked for."""

MAX_BOXES = 31
"""Pieces a flight-ready trajectory has at most (the Crazyflie's 31 without a refit): the
corridor's boxes along the path and up to two around its ends."""


class NotFlightReadyError(NoSolutionError):
    """The certify-and-tighten rounds ended without a flight-ready trajectory."""


@dataclass(frozen=True)
class Round:
    """One optimise-and-certify round (tightening or refining): duration (s), worst
    scenario clearance (m), whether it was flight-ready, the optimisation and certification
    wall times (s; the optimisation's include the arrival rule's nominal flights and
    re-solves), the failing scenarios, the most any flown sample of a failing one missed
    the margin or the room by (m; -inf when none did), the certified nominal flight's
    drift after the trajectory's end (m, ``arrival_drift``), and the optimiser's iterations
    over the round's solves (the arrival rule's re-solves included)."""

    duration: float
    worst_clearance: float
    flight_ready: bool
    optimisation_time: float
    certification_time: float
    failing: int = 0
    worst_shortfall: float = float("-inf")
    drift: float = float("nan")
    iterations: int = 0


@dataclass(frozen=True, eq=False)
class FlightReady:
    """A certified trajectory: its guide plan, corridor (S, 6), the last solution, its
    certificate, the budget and limits it was solved with, the rounds it took, and the wall
    times of the guide path (s: its planning) and of the corridor grown along it."""

    plan: PlanResult
    boxes: np.ndarray
    solution: CorridorSolution
    certificate: Certificate
    budget: TrackingBudget
    limits: DynamicLimits
    rounds: list[Round] = field(default_factory=list)
    guide_time: float = 0.0
    corridor_time: float = 0.0

    @property
    def optimisation_time(self) -> float:
        """s over all rounds (the solves and the arrival rule's nominal flights)."""
        return sum(r.optimisation_time for r in self.rounds)

    @property
    def iterations(self) -> int:
        """The optimiser's iterations over every solve of every round."""
        return sum(r.iterations for r in self.rounds)

    def timings(self) -> dict[str, float]:
        """s: where the wall time went (``guide``, ``corridor``, ``optimisation``,
        ``certification``)."""
        return {
            "guide": self.guide_time,
            "corridor": self.corridor_time,
            "optimisation": self.optimisation_time,
            "certification": self.certification_time,
        }

    @property
    def certification_time(self) -> float:
        """s over all rounds."""
        return sum(r.certification_time for r in self.rounds)

    def summary(self) -> dict:
        """JSON-ready figures."""
        w = self.certificate.worst
        return {
            "flight_ready": self.certificate.flight_ready,
            "scenarios": len(self.certificate.results),
            "worst_scenario": w.scenario.label,
            "worst_clearance": w.min_clearance,
            "rounds": len(self.rounds),
            "iterations": self.iterations,
            "optimisation_time": self.optimisation_time,
            "certification_time": self.certification_time,
            "pieces": len(self.boxes),
            "goal": self.plan.path[-1].tolist(),
            # (the certificate's first flight is the nominal one of the set's first loop,
            # ScenarioSpec.scenarios: as ``quadlab fly`` flies it)
            "nominal_flight_time": self.certificate.results[0].flight_time,
            "arrival_drift": _nominal_drift(self.certificate, self.solution.trajectory),
            "max_budget": float(self.solution.budget.max()),
            "max_tilt": self.limits.max_tilt,
        }


def corridor_for(
    world: World, margin: float, method: str = "astar", **plan_options: object
) -> tuple[PlanResult, np.ndarray, np.ndarray]:
    """(guide plan, joins (S - 1, 3), boxes (S, 6)): a path planned GUIDE_WIDENING wider than
    ``margin`` where the map and the endpoints allow, the corridor grown along it, and
    boxes around its ends where they leave the endpoints more room
    (``trajopt.corridor.with_end_boxes``).

    Raises:
        NoPathError: no path keeps even ``margin``; TrajoptError: no corridor along it.
    """
    s = plan_options.get("start", world.start)
    g = plan_options.get("goal", world.goal)
    ends = np.inf
    if s is not None and g is not None:
        ends = min(float(world.clearance(s)), float(world.clearance(g))) - 1e-3
    error: Exception | None = None
    for widen in GUIDE_WIDENING:
        pm = max(margin, min(margin + widen, ends))
        try:
            p = plan(world, method=method, margin=pm, shortcut=True, **plan_options)
            joins, boxes = grow_corridor(world, p.path, margin, max_boxes=MAX_BOXES - 2)
            joins, boxes = with_end_boxes(world, joins, boxes, p.path[0], p.path[-1], margin)
        except (NoPathError, PlanningError, TrajoptError) as exc:
            # (a widened guide's endpoint may not join the grid: the next is less wide; the
            # last, at the margin itself, raises what it raised)
            error = exc
            continue
        return p, joins, boxes
    raise error  # type: ignore[misc]


def flight_ready_trajectory(
    world: World,
    margin: float = 0.25,
    limits: DynamicLimits | None = None,
    spec: ScenarioSpec | None = None,
    *,
    budget: TrackingBudget | None = None,
    method: str = "astar",
    rounds: int = 12,
    refinements: int = 2,
    processes: int = 2,
    vehicle: VehicleParams | None = None,
    optimiser: str | None = None,
    **plan_options: object,
) -> FlightReady:
    """Optimise, certify and tighten until flight-ready (see the module's docstring).

    Args:
        world: the World (its start and goal unless ``start``/``goal`` are given).
        margin: m every scenario's flight keeps from every obstacle.
        limits: DynamicLimits of the trajectory (default: the pipeline's aggressive ones,
            against the firmware's thrust ceiling when the set flies a firmware loop).
        spec: the ScenarioSpec (default: ``ScenarioSpec()``, the lab's loops).
        budget: the starting TrackingBudget (default: the calibrated budget of the set's
            first setup, ``control.budgets.budget_for``, times the set's
            ``tracking_scale``; the rounds tighten it where any setup's flights fall short).
        method: planner of the guide path; plan_options: passed to it.
        rounds: most optimise-and-certify rounds (a backstop: they stop sooner when two in
            a row make no progress, the stall rule of the module's docstring).
        refinements: most rounds spent loosening a tightened budget that keeps more than
            REFINE_SLACK to spare (``_refined``), after the rounds.
        processes: certification worker processes.
        vehicle: the drone the scenarios fly and the limits' ceiling is taken of (default
            the Crazyflie, ``CRAZYFLIE``; a calibrated one from
            ``control.calibration.vehicle_params``).
        optimiser: the corridor solve's method (``lbfgs_backend.METHODS``; default its
            ``DEFAULT_METHOD``).

    Raises:
        NotFlightReadyError: still failing after ``rounds`` (the worst scenario named), or
            the tightened budget no longer fits the corridor.
        NoPathError, TrajoptError, SolverError: no guide path, corridor or solution.
    """
    from quadlab.experiments.pipeline import loop_limits

    spec = spec or ScenarioSpec()
    veh = vehicle or CRAZYFLIE
    lim = limits or loop_limits(spec.setups, vehicle=vehicle)
    t0 = time.perf_counter()
    asked = plan_options.get("goal", world.goal)  # every flight must end by it
    if asked is not None:
        plan_options = {**plan_options, "goal": hover_goal(world, asked, margin, spec)}
    p, joins, boxes = corridor_for(world, margin, method, **plan_options)
    start, goal = p.path[0], p.path[-1]  # the planner's exact endpoints
    bud = budget or budget_for(spec.setups[:1]).scaled(spec.tracking_scale)
    history: list[Round] = []
    guide_time = p.planning_time
    corridor_time = time.perf_counter() - t0 - guide_time
    durations = None
    failed: tuple[TrackingBudget, Certificate] | None = None  # the last failing round
    floors = np.zeros(len(boxes))  # s: the pieces' least durations (the arrival rule)
    slowed = 0  # solves whose arrival the rule slowed
    nominal = spec.scenarios()[0]  # the nominal flight of the set's first loop

    def one_round(b: TrackingBudget) -> tuple[CorridorSolution, Certificate, tuple]:
        nonlocal floors, slowed
        t1 = time.perf_counter()
        sol = solve_corridor(
            _problem(world, boxes, start, goal, lim, b, floors),
            joins=joins,
            durations=durations,
            method=optimiser,
        )
        iterations = sol.iterations
        # the arrival rule, on the nominal flight alone before the set certifies the result
        while slowed < ARRIVAL_ROUNDS:
            flight = simulate_batch([nominal.job(sol.trajectory, world, veh)])[0]
            more = arrival_floor(sol, arrival_drift(flight, sol.trajectory))
            if more is None:
                break
            slowed += 1
            slower = np.maximum(floors, more)
            try:
                sol = solve_corridor(
                    _problem(world, boxes, start, goal, lim, b, slower),
                    joins=sol.trajectory.joins,
                    durations=sol.durations,
                    method=optimiser,
                )
            except SolverError:
                break  # (the arrival as it was: the set certifies that)
            iterations += sol.iterations
            floors = slower
        t2 = time.perf_counter()
        cert = certify(
            sol.trajectory, world, spec, margin, model=veh, processes=processes, goal=asked
        )
        t3 = time.perf_counter()
        measured = _round_shortfall(world, cert, sol.trajectory, margin)
        history.append(
            Round(
                sol.trajectory.duration,
                cert.worst.min_clearance,
                cert.flight_ready,
                t2 - t1,
                t3 - t2,
                sum(not r.keeps(margin) for r in cert.results),
                float(np.max(measured[0], initial=-np.inf)),
                _nominal_drift(cert, sol.trajectory),
                iterations,
            )
        )
        return sol, cert, measured

    for _ in range(rounds):
        sol, cert, (shortfall, need, lost_control) = one_round(bud)
        if cert.flight_ready:
            best = FlightReady(p, boxes, sol, cert, bud, lim, history, guide_time, corridor_time)
            if failed is None:
                return best
            return _refined(best, failed, refinements, margin, one_round)
        # stalled: two rounds in a row with neither fewer failing scenarios nor a worst
        # miss (of the margin or the room) 1 mm smaller
        if len(history) > 2 and not any(
            history[k].failing < history[k - 1].failing
            or history[k].worst_shortfall <= history[k - 1].worst_shortfall - 1e-3
            for k in (-1, -2)
        ):
            raise NotFlightReadyError(_stalled(world, cert, sol.trajectory.duration, margin))
        if lost_control:
            lim = replace(lim, max_tilt=lim.max_tilt * TILT_BACKOFF)
        if np.any(shortfall >= 0):
            failed = (bud, cert)
            bud = _tightened(bud, shortfall, sol.budget, need)
        joins = sol.trajectory.joins
        durations = sol.durations
    w = cert.worst
    raise NotFlightReadyError(
        f"{world.name}: not flight-ready after {rounds} rounds; worst scenario {w.scenario.label} "
        f"({w.status}, clearance {w.min_clearance:.3f} m"
        + ("" if w.inside_room else ", left the room")
        + f", margin {margin:g} m)"
    )


def hover_goal(world: World, goal: object, margin: float, spec: ScenarioSpec) -> np.ndarray:
    """(3,) the point the trajectory ends at: ``goal``, or where it lacks the room for the
    set's hovers (a loop without a position integral settles below or above its setpoint
    when the vehicle is heavier or weaker than it believes, ``control.hover``), the nearest
    point straight above or below it that has the room (margin + HOVER_ALLOWANCE on the
    whole vertical range of the set's hovers, or the margin alone where no point has more)
    and keeps every hover within GOAL_TOLERANCE of ``goal``
    (``planners.endpoints.hover_point``); the hovers' offsets times the set's
    ``tracking_scale``, as the set judges them. maze_2022_2's goal is 0.301 m above a
    block: the report's controller with 5 % less thrust hovers 5.8 cm below its setpoint, so
    it ends 1.2 cm higher.

    Raises:
        NotFlightReadyError: no such point keeps even the margin (the set's hovers there
            would come closer, whatever the trajectory: say how close).
    """
    g = np.asarray(goal, dtype=float)
    if g.shape != (3,) or not np.all(np.isfinite(g)):
        return g  # the planner names the bad goal
    # the set judges every flight's offset from its path (a hover's from the goal) that
    # many times larger (``ScenarioSpec.tracking_scale``)
    below, above = (spec.tracking_scale * h for h in hover_range(spec.scenarios()))
    reach = GOAL_TOLERANCE - max(below, above)
    for need in (margin + HOVER_ALLOWANCE, margin):
        p = hover_point(world, g, need, below, above, reach)
        if hover_clearance(world, p, below, above)[0] >= need:
            return p
    c = float(hover_clearance(world, g, below, above)[0])
    raise NotFlightReadyError(
        f"{world.name}: the goal {np.round(g, 3).tolist()} has no room for the scenarios' "
        f"hovers: their loops settle up to {below * 100:.1f} cm below and {above * 100:.1f} cm "
        "above their setpoint (a position loop without an integral, control.hover), and no "
        f"end point within {max(reach, 0.0) * 100:.1f} cm of the goal keeps {margin:g} m over "
        f"that range (at the goal: {c:.3f} m)"
    )


ARRIVAL_DRIFT = 0.07
"""m the arrival rule (``arrival_floor``) aims the nominal flight's drift after the
trajectory's end at: 3 cm inside GOAL_TOLERANCE."""
ARRIVAL_EXPONENT = 3.0
"""The drift taken as proportional to the arrival's durations to the power
-ARRIVAL_EXPONENT (a time scaling by f divides the jerk the loop lags by f^3; slowing the
last piece alone, test_maze and maze_2022_3 drifted as its duration to the -3 to -5: the
least steep of those asks the most of a step)."""
ARRIVAL_DECAY = 2.7
"""1/s: the rate at which the report controller's position error forgets the reference
(kd / 2 of its position loop, ``control.gains.report_gains``; the error at the
trajectory's end weighs what the reference did s seconds before by about
exp(-ARRIVAL_DECAY s)). It is the first loop of the default and the report sets; a set
led by another loop is slowed with the same weights."""
ARRIVAL_ROUNDS = 2
"""Most re-solves spent slowing the arrival, over all rounds (test_maze's first solve
strays 0.137 m; the rule's first step brings it to 0.048 m, lab_maze_2's 0.140 m to
0.098 m)."""


def arrival_drift(flight: FlightLog | ScenarioResult, trajectory: PiecewisePolynomial) -> float:
    """m: the farthest ``flight`` (its ``t`` (N,) s and ``positions`` (N, 3) m) strays from
    ``trajectory``'s end once the trajectory has ended (0 if it was not flown that long)."""
    end = np.asarray(trajectory.evaluate(trajectory.duration))[:3]
    after = flight.positions[flight.t >= trajectory.duration]
    return float(np.max(np.linalg.norm(after - end, axis=1), initial=0.0))


def arrival_floor(solution: CorridorSolution, drift: float) -> np.ndarray | None:
    """The arrival rule: (S,) s least durations that slow ``solution``'s arrival, or None
    when its nominal flight strays at most GOAL_TOLERANCE from the trajectory's end once the
    trajectory has ended (``drift``, m: ``arrival_drift`` of the nominal flight of the set's
    first loop, the flight ``quadlab fly`` makes).

    A loop that lags its reference is still off it when the reference comes to rest, and
    the flight time counts until the flight stays within GOAL_TOLERANCE of the goal: a
    flight that is still (or again) farther than that after the end is counted until it
    settles. test_maze's nominal flight (report set) strays 0.119 m and flies 4.11 s for
    a 3.91 s trajectory; with its arrival slowed by this rule it strays 0.044 m and flies
    3.83 s for 4.10 s, and lab_maze_1's 0.150 m and 1.80 s for 1.55 s become 0.077 m and
    1.50 s for 1.71 s. With the drift d taken as the arrival's durations to the power
    -ARRIVAL_EXPONENT, each piece ending s before the end is asked for
    (d / ARRIVAL_DRIFT)^(w / ARRIVAL_EXPONENT) times its duration, w = exp(-ARRIVAL_DECAY s)
    its weight in the error at the end; every piece keeps at least the duration it had, so
    the optimiser cannot take the time back from the pieces before. Where the drift is
    below the tolerance the rule does not act: there it decides nothing, and slowing the
    arrival there shrank it little (maze_2022_1: 0.084 m to 0.079 m for 0.1 s more)."""
    if not drift > GOAL_TOLERANCE:
        return None
    traj = solution.trajectory
    weight = np.exp(-ARRIVAL_DECAY * (traj.duration - traj.breaks[1:]))
    return solution.durations * (drift / ARRIVAL_DRIFT) ** (weight / ARRIVAL_EXPONENT)


def _nominal_drift(certificate: Certificate, trajectory: PiecewisePolynomial) -> float:
    """m: ``arrival_drift`` of the certificate's first flight, the nominal one of the set's
    first loop (``certify`` flies ``ScenarioSpec.scenarios`` in order, that one first)."""
    return arrival_drift(certificate.results[0], trajectory)


REFINE_SLACK = 0.03
"""m: a flight-ready round after a tightened one whose worst flight keeps more than this
beyond the margin and the room is refined (``_refined``)."""
REFINE_TARGET = 0.01
"""m beyond the margin and the room the refinement's interpolation aims the worst flight
at."""


def _refined(
    best: FlightReady,
    failed: tuple[TrackingBudget, Certificate],
    refinements: int,
    margin: float,
    one_round: Callable[[TrackingBudget], tuple[CorridorSolution, Certificate, tuple]],
) -> FlightReady:
    """The fastest flight-ready trajectory of at most ``refinements`` more rounds between
    the last budget that failed (``failed``: it and its certificate) and the one that passed
    (``best``), by regula falsi on the worst flight's slack (the least a flown sample keeps beyond the margin and the room, m;
    negative: missed): budgets B(l) = B_fail + l (B_pass - B_fail) in every piece's gain
    factor and extra, the slack taken as linear in l and aimed at REFINE_TARGET, l kept in
    [0.2, 0.8] of the bracket so that it shrinks. A tightening step asks each short piece
    for its whole shortfall although the slower flight errs less, so the round that passes
    can keep several centimetres to spare (test_maze across report and RotorPy's
    SE3Control: 8 cm at 6.3 s). Every trajectory returned is certified; a round that fails
    or cannot be solved only narrows the bracket or ends the refinement."""
    lo, f_lo = failed[0], failed[1].worst_slack()
    hi, f_hi = best.budget, best.certificate.worst_slack()
    S = len(best.boxes)
    for _ in range(refinements):
        if f_hi <= REFINE_SLACK:
            break
        # (a failed flight that lost control can keep its margin: then bisect)
        gap = f_hi - f_lo
        lam = float(np.clip((REFINE_TARGET - f_lo) / gap, 0.2, 0.8)) if gap > 0 else 0.5
        mid = replace(
            hi,
            scale=tuple(lo.scales(S) + lam * (hi.scales(S) - lo.scales(S))),
            extra=tuple(lo.extras(S) + lam * (hi.extras(S) - lo.extras(S))),
        )
        try:
            sol, cert, _ = one_round(mid)
        except (TrajoptError, SolverError, NotFlightReadyError):
            break
        f = cert.worst_slack()
        if cert.flight_ready:
            if sol.trajectory.duration < best.solution.trajectory.duration:
                best = replace(best, solution=sol, certificate=cert, budget=mid)
            hi, f_hi = mid, f
        else:
            lo, f_lo = mid, f
    return best


TILT_BACKOFF = 0.85
"""Factor on the tilt limit for the next round when a flight lost control (a loop that
turns the vehicle over near full thrust and tilt: the report controller at 100 Hz on
over_under, at 500 Hz with 5 % less thrust on maze_2026_2; 60 to 46 degrees fixed both
for 1-4 % more flight time, where the budget, which acts on clearance, could not)."""
SAMPLE_TOLERANCE = 0.006
"""m: a flown sample within this of missing the margin counts as short when its flight
missed it (the exact clearance is taken between samples, up to 6 m/s x 2 ms apart, and
clearance is 1-Lipschitz, so the closest point lies within half a step of a sample)."""


def _round_shortfall(
    world: World, cert: Certificate, trajectory: object, margin: float
) -> tuple[np.ndarray, np.ndarray, bool]:
    """((S,) m each piece fell short by in the failing scenarios, -inf where none did;
    (S,) m the error those flights made there toward the walls of the room they left
    (``Certificate.piece_need``; -inf where none left it); whether a flight lost control).
    A flight that came closer than the margin or left the room counts on the pieces whose
    samples came within SAMPLE_TOLERANCE of it. NotFlightReadyError for a flight that failed otherwise (it did
    not settle at the goal): neither a tighter budget nor gentler limits can help."""
    missed = []
    lost_control = False
    for r in cert.results:
        if r.keeps(margin):
            continue
        if r.min_clearance < margin or not r.inside_room:
            missed.append(r)
        elif r.status == "diverged":
            lost_control = True
        else:
            raise NotFlightReadyError(
                f"{world.name}: scenario {r.scenario.label} {r.status} without coming closer "
                f"than the margin or leaving the room (clearance {r.min_clearance:.3f} m): "
                "a tighter budget cannot help (a loop that cannot settle within "
                "control.simulator.GOAL_TOLERANCE of the goal, e.g. a steady hover offset)"
            )
    # over the flights that missed together: the per-piece maximum of their shortfalls is
    # the maximum of each one's, so the pieces within SAMPLE_TOLERANCE are the same
    them = Certificate(margin, missed, world)
    short = them.piece_shortfall(trajectory)
    near = short > -SAMPLE_TOLERANCE
    out = np.where(near, np.maximum(short, 0.0), -np.inf)
    return out, them.piece_need(trajectory), lost_control


def _stalled(world: World, cert: Certificate, duration: float, margin: float) -> str:
    """Why tightening stopped helping: the worst scenario, when and where it fell short."""
    w = cert.worst
    t = w.worst_time(world, margin)
    k = int(np.searchsorted(w.t, t)) if len(w.t) else 0
    where = np.round(w.positions[min(k, len(w.positions) - 1)], 3).tolist() if len(w.t) else "?"
    if t <= duration:
        when = f"at t = {t:.2f} s"
    elif w.status == "completed":
        when = (
            f"{t - duration:.2f} s after the trajectory ended, hovering at the goal (a steady "
            "offset no trajectory removes: the goal needs more clearance than the margin)"
        )
    else:
        when = f"{t - duration:.2f} s after the trajectory ended (overshooting the goal)"
    return (
        f"{world.name}: a tighter budget stopped helping; worst scenario {w.scenario.label} "
        f"({w.status}, clearance {w.min_clearance:.3f} m"
        + ("" if w.inside_room else ", left the room")
        + f", margin {margin:g} m) at {where}, {when}"
    )


def _tightened(
    budget: TrackingBudget,
    shortfall: np.ndarray,
    predicted: np.ndarray,
    need: np.ndarray | None = None,
) -> TrackingBudget:
    """The budget asking more of each piece that fell short (shortfall_i >= 0;
    ``predicted`` (S,) the budgets the trajectory was solved with): TIGHTEN_STEP beyond
    shortfall_i, through its gain factor, and the piece before it (whose jerk and
    acceleration its budget covers), where the budget has a gain part (at the same jerk and
    acceleration it then predicts that much more, so the optimiser keeps further from the
    faces or slows down), else through its ``extra``. On the last piece, the arrival,
    TIGHTEN_STEP beyond need_i - predicted_i where that is more (``need`` (S,): the error
    of the flights that left the room, ``Certificate.piece_need``): the reference comes to
    rest at the goal with room to the wall behind it, so a flight that overshoots through
    that wall erred by the room and the distance outside both, where elsewhere the
    reference keeps its budget from the corridor's face the flight erred towards (spending
    the room there too made lab_maze_3 across report and rotorpy 7.7 s instead of 6.7 s;
    the arrival alone made 6 generated mazes flight-ready that stalled before)."""
    S = len(predicted)
    base = budget.scales(S)
    extra = budget.extras(S).copy()
    scale = base.copy()
    gain_part = predicted - budget.floor - extra
    for i in np.nonzero(shortfall >= 0)[0]:
        more = shortfall[i]
        if need is not None and i == S - 1:  # the arrival: see the docstring
            more = max(more, need[i] - predicted[i])
        more += TIGHTEN_STEP
        if gain_part[i] > 1e-3:
            factor = (gain_part[i] + more) / gain_part[i]
            # the piece before it too: a flight's error lags its cause (the budget's J_i and
            # A_i cover piece i - 1 as well), so a corner is entered slower
            for k in range(max(i - 1, 0), i + 1):
                scale[k] = max(scale[k], base[k] * factor)
        else:
            extra[i] += more
    return replace(budget, extra=tuple(extra), scale=tuple(scale))


def _problem(
    world: World,
    boxes: np.ndarray,
    start: np.ndarray,
    goal: np.ndarray,
    limits: DynamicLimits,
    budget: TrackingBudget,
    floors: np.ndarray | None = None,
) -> CorridorProblem:
    """The round's CorridorProblem; NotFlightReadyError when a tightened budget no longer
    fits its corridor (the problem's own check says where)."""
    try:
        least = () if floors is None or not np.any(floors > 0) else tuple(floors)
        return CorridorProblem(boxes, start, goal, limits, budget, min_durations=least)
    except TrajoptError as exc:
        if not (budget.extra or budget.scale):
            raise
        raise NotFlightReadyError(
            f"{world.name}: the budget the scenarios need no longer fits the corridor: {exc}"
        ) from None
