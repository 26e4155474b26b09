"""The chain every command shares: plan, generate a trajectory, verify its margin."""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np
from quadlab.maps import MarginCheck, World
from quadlab.planners import NoPathError, PlanResult, plan
from quadlab.trajopt import PiecewisePolynomial, TrajoptError, constant_velocity, min_snap
from quadlab.trajopt.headroom import use_headroom
from quadlab.trajopt.limits import DynamicLimits, check_limits
from quadlab.trajopt.phase_plane import phase_plane_bound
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
    a faster trajectory, or a longer route); ``headroom``: after the uniform scaling to the
    limits, fly faster wherever they leave room, with the speed-up smoothed over this many
    seconds (``trajopt.headroom.use_headroom``; 0 for none)."""

    order: int
    clearance_weight: float = 0.0
    preferred_clearance: float = 0.6
    approach: float = 0.0
    allowance: float = TRACKING_ALLOWANCE
    headroom: float = 0.0


_SHAPES = tuple(
    TrackableCandidate(order, approach=approach, allowance=allowance)
    for order in (4, 3)
    for allowance in (TRACKING_ALLOWANCE, TRACKING_ALLOWANCE / 2, 0.0)
    for approach in (0.0, 0.25)
) + tuple(TrackableCandidate(3, 10.0, 0.6, approach) for approach in (0.0, 0.25))
HEADROOM_WINDOWS = (0.6, 1.0, 0.0)
"""s: the speed-up smoothing windows tried for every shape (0: the uniform scaling only)."""
TRACKABLE_CANDIDATES = tuple(replace(c, headroom=h) for h in HEADROOM_WINDOWS for c in _SHAPES)
"""Tried by ``make_trajectory(..., trackable_by=...)``; of the trajectories every named
controller flies keeping the margin, the one the first named controller flies soonest to
the goal (flight time) wins, those within BOUND_RATIO of their bound first. A controller
without angular-rate feedforward errs by about its lag x jerk / position gain (~0.24 s /
6.5 s^-2 = 0.037 s^3 x jerk for RotorPy's SE3Control on the Crazyflie), so minimum jerk,
paths that keep clear where the map has room, and a straight final approach let it fly
faster; so does using the limits' headroom where the uniform scaling leaves it (the
headroom variants come first: they are shorter, so the duration cap drops more of the
rest). Which combination is fastest depends on the map (a berth weight of 3 or 6 per metre
never won on 15 shared maps; 10 did once)."""


BOUND_RATIO = 1.5
"""The issue's bar for a flight against the time-optimal bound along its own path (exact
thrust ball, ``trajopt.phase_plane``). Of the trackable candidates, those flown within it
are preferred to any flown beyond it, however soon: a trajectory that needs its tracking
retime to slow it far below its path's limits depends most on the simulated controllers'
quirks (on test_maze the soonest flight, 4.36 s, is 1.52x its bound after a 34 % tracking
slowdown; the one chosen flies 4.40 s, 1.42x, after 19 %)."""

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
    limits: DynamicLimits = AGGRESSIVE_LIMITS

    def summary(self) -> dict:
        """JSON-ready summary (duration, segments, generation time, peak speed, clearance;
        for the smooth kinds also the time-optimal bound along the path under ``limits``'
        thrust, ``trajopt.phase_plane``, and the duration over it)."""
        limits = check_limits(self.trajectory, self.limits).as_dict()
        if self.kind != "constant-velocity":  # a polyline's corners would need stops
            bound = phase_plane_bound(self.trajectory, self.limits.thrust_accel)
            limits.update(
                time_optimal_bound=bound, duration_over_bound=self.trajectory.duration / bound
            )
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
    bound_ratio: float | None = BOUND_RATIO,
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
        bound_ratio: ``trackable_by`` only: candidates the first controller flies within this
            many times their path's time-optimal bound are preferred (see BOUND_RATIO);
            None: the soonest flight wins outright.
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
                "min-snap-optimized",
                p,
                safe.trajectory,
                safe.generation_time,
                safe.margin_check,
                limits=lim,
            )
        return _trackable(
            world, method, margin, lim, tuple(trackable_by), bound_ratio, plan_options
        )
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


@dataclass(frozen=True, eq=False)
class _Choice:
    """A tracked candidate: its plan, TrackedTrajectory, planner options, the first
    controller's flight time (s), its ratio to the bound, and whether that is beyond the bar."""

    cand: TrackableCandidate
    plan: PlanResult
    tracked: object
    opts: dict
    flight_time: float
    ratio: float
    beyond_bar: bool

    @property
    def rank(self) -> tuple[bool, float]:
        return (self.beyond_bar, self.flight_time)

    @property
    def duration(self) -> float:
        return self.tracked.trajectory.duration


def _trackable(
    world: World,
    method: str,
    margin: float,
    limits: DynamicLimits,
    names: tuple[str, ...],
    bound_ratio: float | None,
    plan_options: dict,
) -> TrajectoryResult:
    """Of the TRACKABLE_CANDIDATES' trajectories that every named controller flies keeping
    ``margin``, the one the first named controller flies to the goal soonest, those within
    ``bound_ratio`` of their path's bound first (a wide-berth setting given in
    ``plan_options`` is kept)."""
    if bound_ratio is not None and not (np.isfinite(bound_ratio) and bound_ratio >= 1.0):
        raise TrajoptError(f"bound_ratio must be >= 1 or None, got {bound_ratio}")
    from quadlab.control.errors import ControlError
    from quadlab.control.tracking import retime_until_tracked, tracking_controllers

    controllers = tracking_controllers(names)
    t0 = time.perf_counter()
    best, failures, tried = None, [], set()
    built: dict[tuple, tuple[PlanResult, SafeTrajectory] | Exception] = {}
    for cand in TRACKABLE_CANDIDATES:
        opts = dict(plan_options)
        if "clearance_weight" not in opts:
            opts["clearance_weight"] = cand.clearance_weight
            opts["preferred_clearance"] = cand.preferred_clearance
        shape = (
            cand.order,
            cand.approach,
            cand.allowance,
            opts["clearance_weight"],
            opts.get("preferred_clearance"),
        )
        if (shape, cand.headroom) in tried:  # the caller's berth makes some the same
            continue
        tried.add((shape, cand.headroom))
        if shape not in built:  # the headroom variants share their shape's build
            try:
                built[shape] = _optimized(
                    world, method, margin, limits, opts, cand.order, cand.approach, cand.allowance
                )
            except (NoPathError, TrajoptError) as exc:
                built[shape] = exc
        try:
            if isinstance(built[shape], Exception):
                raise built[shape]
            p, safe = built[shape]
            traj = (
                use_headroom(safe.trajectory, limits, window=cand.headroom)
                if cand.headroom
                else safe.trajectory
            )
            # retiming only slows a trajectory down: one already well past the best one's
            # duration cannot win (flight times follow durations to within ~0.3 s), unless
            # the best is beyond the bound ratio and this one may not be
            cap = None if best is None or best.beyond_bar else PRUNE_FACTOR * best.duration
            if cap is not None and traj.duration > cap:
                continue
            tracked = retime_until_tracked(
                traj,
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
        ratio = settle / phase_plane_bound(tracked.trajectory, limits.thrust_accel)
        here = _Choice(
            cand, p, tracked, opts, settle, ratio, bound_ratio is not None and ratio > bound_ratio
        )
        if best is None or here.rank < best.rank:
            best = here
    if best is None:
        raise ControlError(
            f"no trackable trajectory for {', '.join(names)} keeping {margin:g} m; "
            + " | ".join(failures)
        )
    cand, p, tracked, opts, ratio = best.cand, best.plan, best.tracked, best.opts, best.ratio
    options = {
        "objective": f"min-{ORDERS[cand.order]}",
        "clearance_weight": opts["clearance_weight"],
        "preferred_clearance": opts["preferred_clearance"],
        "approach": cand.approach,
        "allowance": cand.allowance,
        "headroom": cand.headroom,
        "flight_over_bound": ratio,
        "retime_rounds": tracked.rounds,
        "slowdown": tracked.slowdown,
        "tracking_flights": {
            n: {k: f[k] for k in ("status", "flight_time", "min_clearance")}
            for n, f in tracked.flights.items()
        },
    }
    kind = f"min-{ORDERS[cand.order]}-trackable"
    gen = time.perf_counter() - t0
    return TrajectoryResult(kind, p, tracked.trajectory, gen, tracked.margin_check, options, limits)
