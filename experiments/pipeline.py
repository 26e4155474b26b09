"""The chain every command shares: plan, generate a trajectory, verify its margin."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from quadlab.maps import MarginCheck, World
from quadlab.planners import NoPathError, PlanResult, plan
from quadlab.trajopt import PiecewisePolynomial, TrajoptError, constant_velocity, min_snap
from quadlab.trajopt.limits import DynamicLimits, check_limits
from quadlab.trajopt.safe import ORDERS, SafeTrajectory, safe_min_snap
from quadlab.trajopt.verify import verify_trajectory

KINDS = ("constant-velocity", "min-snap")
"""Trajectory kinds: the report's constant velocity on the dense path; minimum snap on the
shortcut waypoints (distance / speed times, or with ``optimize_time`` the collision-safe,
time-optimised and limit-scaled minimum snap of ``trajopt.safe``)."""

TRACKING_ALLOWANCE = 0.05
"""m added to the flown margin for the optimised trajectory (the controller's tracking error
eats into the clearance); the planner keeps another PLANNING_SLACK so the polynomial has room."""
PLANNING_SLACK = 0.02
AGGRESSIVE_LIMITS = DynamicLimits(
    thrust_fraction=0.8, max_tilt=1.047, max_speed=6.0, max_body_rate=30.0
)
"""Limits of the optimised trajectories: 80 % of the Crazyflie's thrust, 60 degrees of tilt."""


@dataclass(frozen=True)
class TrackableCandidate:
    """One way to build a trackable trajectory: the objective's derivative order (4 snap,
    3 jerk), the planner's wide-berth cost (``clearance_weight`` 1/m, 0 for the shortest
    path; ``preferred_clearance`` m), the straight final ``approach`` (m, 0 for none;
    ``trajopt.safe.with_approach``) and the clearance ``allowance`` (m) the trajectory keeps
    beyond the margin (the flights are checked anyway; more room for them can still make
    a faster trajectory, or a longer route)."""

    order: int
    clearance_weight: float = 0.0
    preferred_clearance: float = 0.6
    approach: float = 0.0
    allowance: float = TRACKING_ALLOWANCE


TRACKABLE_CANDIDATES = tuple(
    TrackableCandidate(order, approach=approach, allowance=allowance)
    for order in (4, 3)
    for allowance in (TRACKING_ALLOWANCE, TRACKING_ALLOWANCE / 2, 0.0)
    for approach in (0.0, 0.25)
) + tuple(
    TrackableCandidate(3, weight, preferred, approach)
    for weight, preferred in ((3.0, 0.5), (6.0, 0.5), (10.0, 0.6))
    for approach in (0.0, 0.25)
)
"""Tried by ``make_trajectory(..., trackable_by=...)``; of the trajectories every named
controller flies keeping the margin, the one the first named controller flies soonest to
the goal (flight time) wins. A controller without angular-rate feedforward errs by about
its lag x jerk / position gain (~0.24 s / 6.5 s^-2 = 0.037 s^3 x jerk for RotorPy's
SE3Control on the Crazyflie), so minimum jerk, paths that keep clear where the map has
room, and a straight final approach let it fly faster; which combination is fastest
depends on the map."""


PRUNE_FACTOR = 1.25
"""A trackable candidate is dropped once its duration exceeds this many times the best's."""


@dataclass(frozen=True)
class TrajectoryResult:
    """A planned path, the trajectory generated along it and its margin check."""

    kind: str
    plan: PlanResult
    trajectory: PiecewisePolynomial
    generation_time: float
    check: MarginCheck
    options: dict = field(default_factory=dict)

    def summary(self) -> dict:
        """JSON-ready summary (duration, segments, generation time, peak speed, clearance)."""
        limits = check_limits(self.trajectory, AGGRESSIVE_LIMITS).as_dict()
        return {
            **limits,
            "kind": self.kind,
            "planner": self.plan.method,
            "duration": self.trajectory.duration,
            "segments": self.trajectory.num_segments,
            "generation_time": self.generation_time,
            "planning_time": self.plan.planning_time,
            "min_clearance": self.check.min_clearance,
            "margin": self.check.margin,
            "keeps_margin": self.check.ok,
            **self.options,
        }


def make_trajectory(
    world: World,
    kind: str = "constant-velocity",
    *,
    method: str = "astar",
    speed: float = 1.0,
    margin: float = 0.25,
    optimize_time: bool = False,
    limits: DynamicLimits | None = None,
    trackable_by: tuple[str, ...] = (),
    **plan_options: object,
) -> TrajectoryResult:
    """Plan with ``method`` and build a trajectory of ``kind``.

    Args:
        world: the World (its start and goal unless ``start``/``goal`` are given).
        kind: see KINDS.
        method: planner.
        speed: m/s for the distance / speed allocation.
        margin: clearance the trajectory keeps (for ``optimize_time``: the *flown* margin;
            the trajectory keeps margin + TRACKING_ALLOWANCE where the endpoints allow).
        optimize_time: min-snap only: collision-safe, time-optimised and scaled to ``limits``.
        limits: DynamicLimits for ``optimize_time`` (default AGGRESSIVE_LIMITS).
        trackable_by: ``optimize_time`` only: controller names ("report", "rotorpy") whose
            simulated flights must keep ``margin``; each of the TRACKABLE_CANDIDATES is
            slowed where they do not (``control.tracking.retime_until_tracked``), and the
            one the first named controller flies to the goal soonest is returned (kind
            "min-snap-trackable" or "min-jerk-trackable"; its summary names the settings).
        plan_options: passed to ``planners.plan`` (resolution, start, goal, ...).
    """
    if kind not in KINDS:
        raise TrajoptError(f"unknown trajectory kind {kind!r} (expected one of {KINDS})")
    if optimize_time and kind != "min-snap":
        raise TrajoptError("optimize_time applies to the min-snap kind only")
    if trackable_by and not optimize_time:
        raise TrajoptError("trackable_by applies with optimize_time only")
    if optimize_time:
        lim = limits or AGGRESSIVE_LIMITS
        if not trackable_by:
            p, safe = _optimized(world, method, margin, lim, plan_options)
            return TrajectoryResult(
                "min-snap-optimized", p, safe.trajectory, safe.generation_time, safe.margin_check
            )
        return _trackable(world, method, margin, lim, tuple(trackable_by), plan_options)
    p = plan(
        world, method=method, margin=margin, shortcut=kind != "constant-velocity", **plan_options
    )
    t0 = time.perf_counter()
    traj = (
        constant_velocity(p.path, speed)
        if kind == "constant-velocity"
        else min_snap(p.path, speed=speed)
    )
    gen = time.perf_counter() - t0
    return TrajectoryResult(kind, p, traj, gen, verify_trajectory(world, traj, margin))


def optimized_margins(
    world: World,
    margin: float,
    start: object = None,
    goal: object = None,
    allowance: float = TRACKING_ALLOWANCE,
) -> tuple[float, float]:
    """(trajectory margin, planning margin) for a flown ``margin``: TRACKING_ALLOWANCE and
    PLANNING_SLACK are added where the start and goal are clear enough to allow it."""
    s = world.start if start is None else start
    g = world.goal if goal is None else goal
    ends = margin
    if s is not None and g is not None:
        ends = min(float(world.clearance(s)), float(world.clearance(g))) - 1e-3
    # the planner keeps PLANNING_SLACK more than the trajectory wherever the endpoints allow,
    # so the polynomial has room to curve (with no slack, insertion could never converge)
    traj_margin = max(margin, min(margin + allowance, ends - PLANNING_SLACK))
    return traj_margin, max(traj_margin, min(traj_margin + PLANNING_SLACK, ends))


def flight_problem(summary: dict, margin: float) -> str | None:
    """Why a simulated flight (``FlightLog.summary()``) does not count as a success at
    ``margin`` m: it did not complete and stay at the goal, or flew closer than the margin.
    None when it counts."""
    if not summary["success"]:
        return f"flight {summary['status']}"
    if summary["min_clearance"] < margin:
        return f"flown clearance {summary['min_clearance']:.3f} m < margin {margin:g} m"
    return None


def _optimized(
    world: World,
    method: str,
    margin: float,
    limits: DynamicLimits,
    plan_options: dict,
    order: int = 4,
    approach: float = 0.0,
    allowance: float = TRACKING_ALLOWANCE,
) -> tuple[PlanResult, SafeTrajectory]:
    """Plan with the optimised margins and build the collision-safe, limit-scaled trajectory."""
    # the extra clearance is worth having where the map has room for it: a map too narrow
    # for it falls back to half of it, then to none
    for extra in dict.fromkeys((allowance, allowance / 2, 0.0)):
        traj_margin, plan_margin = optimized_margins(
            world, margin, plan_options.get("start"), plan_options.get("goal"), extra
        )
        try:
            p = plan(world, method=method, margin=plan_margin, shortcut=True, **plan_options)
            break
        except NoPathError:
            if extra == 0.0:
                raise
    return p, safe_min_snap(world, p.path, traj_margin, limits, order=order, approach=approach)


def _trackable(
    world: World,
    method: str,
    margin: float,
    limits: DynamicLimits,
    names: tuple[str, ...],
    plan_options: dict,
) -> TrajectoryResult:
    """Of the TRACKABLE_CANDIDATES' trajectories that every named controller flies keeping
    ``margin``, the one the first named controller flies to the goal soonest (a wide-berth
    setting given in ``plan_options`` is kept)."""
    from quadlab.control.errors import ControlError
    from quadlab.control.tracking import retime_until_tracked, tracking_controllers

    controllers = tracking_controllers(names)
    t0 = time.perf_counter()
    best, failures, tried = None, [], set()
    for cand in TRACKABLE_CANDIDATES:
        opts = dict(plan_options)
        if "clearance_weight" not in opts:
            opts["clearance_weight"] = cand.clearance_weight
            opts["preferred_clearance"] = cand.preferred_clearance
        key = (
            cand.order,
            cand.approach,
            cand.allowance,
            opts["clearance_weight"],
            opts.get("preferred_clearance"),
        )
        if key in tried:  # the caller's berth setting makes some candidates the same
            continue
        tried.add(key)
        try:
            p, safe = _optimized(
                world, method, margin, limits, opts, cand.order, cand.approach, cand.allowance
            )
            # retiming only slows a trajectory down: one already well past the best one's
            # duration cannot win (flight times follow durations to within ~0.3 s)
            cap = None if best is None else PRUNE_FACTOR * best[2].trajectory.duration
            if cap is not None and safe.trajectory.duration > cap:
                continue
            tracked = retime_until_tracked(
                safe.trajectory,
                world,
                controllers,
                margin,
                limits=limits,
                max_rounds=30,
                max_duration=cap,
            )
        except (NoPathError, TrajoptError, ControlError) as exc:  # none from this candidate
            failures.append(f"{cand}: {exc}")
            continue
        settle = tracked.flights[names[0]]["flight_time"]
        if best is None or settle < best[4]:
            best = (cand, p, tracked, opts, settle)
    if best is None:
        raise ControlError(
            f"no trackable trajectory for {', '.join(names)} keeping {margin:g} m; "
            + " | ".join(failures)
        )
    cand, p, tracked, opts, _ = best
    options = {
        "objective": f"min-{ORDERS[cand.order]}",
        "clearance_weight": opts["clearance_weight"],
        "preferred_clearance": opts["preferred_clearance"],
        "approach": cand.approach,
        "allowance": cand.allowance,
        "retime_rounds": tracked.rounds,
        "slowdown": tracked.slowdown,
        "tracking_flights": {
            n: {k: f[k] for k in ("status", "flight_time", "min_clearance")}
            for n, f in tracked.flights.items()
        },
    }
    kind = f"min-{ORDERS[cand.order]}-trackable"
    gen = time.perf_counter() - t0
    return TrajectoryResult(kind, p, tracked.trajectory, gen, tracked.margin_check, options)
