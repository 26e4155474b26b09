"""Trackable trajectories: the candidate shapes, each flown by the named controllers and
slowed where they come too close (``control.tracking.retime_until_tracked``), and the
choice among them (``make_trajectory(..., trackable_by=...)`` calls this)."""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np
from quadlab.control.errors import ControlError
from quadlab.control.tracking import TrackedTrajectory, retime_until_tracked, tracking_controllers
from quadlab.experiments.pipeline import (
    BOUND_RATIO,
    TRACKING_ALLOWANCE,
    TrajectoryResult,
    optimized_trajectory,
)
from quadlab.maps import World
from quadlab.planners import NoPathError, PlanResult
from quadlab.trajopt import TrajoptError
from quadlab.trajopt.headroom import use_headroom
from quadlab.trajopt.limits import DynamicLimits
from quadlab.trajopt.phase_plane import phase_plane_bound
from quadlab.trajopt.safe import ORDERS, SafeTrajectory

__all__ = ["BOUND_RATIO", "HEADROOM_WINDOWS", "TRACKABLE_CANDIDATES", "TrackableCandidate"]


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


PRUNE_FACTOR = 1.25
"""A trackable candidate is dropped once its duration exceeds this many times the best's."""


@dataclass(frozen=True, eq=False)
class _Choice:
    """A tracked candidate: its plan, TrackedTrajectory, planner options, the first
    controller's flight time (s), its ratio to the bound, and whether that is beyond the bar."""

    cand: TrackableCandidate
    plan: PlanResult
    tracked: TrackedTrajectory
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


def trackable_trajectory(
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
    setups = tracking_controllers(names)
    # the candidates are searched with the direct loop's controllers (compiled, fast); the
    # firmware loops then fly the best few and slow them further where they need it
    controllers = {n: c for n, c in setups.items() if not c.uses_firmware} or setups
    ranker = next(iter(controllers))  # the first named of them ranks the candidates
    t0 = time.perf_counter()
    best, failures, tried, choices = None, [], set(), []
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
                built[shape] = optimized_trajectory(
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
        settle = tracked.flights[ranker]["flight_time"]
        ratio = settle / phase_plane_bound(tracked.trajectory, limits.thrust_accel)
        here = _Choice(
            cand, p, tracked, opts, settle, ratio, bound_ratio is not None and ratio > bound_ratio
        )
        choices.append(here)
        if best is None or here.rank < best.rank:
            best = here
    if best is not None and len(controllers) < len(setups):
        best = _in_every_loop(choices, world, setups, margin, limits, bound_ratio, failures)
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
        "tracking_setups": {n: c.describe() for n, c in setups.items()},
    }
    kind = f"min-{ORDERS[cand.order]}-trackable"
    gen = time.perf_counter() - t0
    return TrajectoryResult(kind, p, tracked.trajectory, gen, tracked.margin_check, options, limits)


FIRMWARE_TRIES = 3
"""Direct-loop winners (best first) the firmware loops try before giving up."""


def _in_every_loop(
    choices: list[_Choice],
    world: World,
    setups: dict,
    margin: float,
    limits: DynamicLimits,
    bound_ratio: float | None,
    failures: list[str],
) -> _Choice | None:
    """The best of the direct loop's choices, retimed until every setup (the firmware loops
    too) keeps ``margin``; None when none of the first FIRMWARE_TRIES can be."""
    first = next(iter(setups))
    for c in sorted(choices, key=lambda c: c.rank)[:FIRMWARE_TRIES]:
        try:
            again = retime_until_tracked(
                c.tracked.trajectory, world, setups, margin, limits=limits, max_rounds=30
            )
        except ControlError as exc:
            failures.append(f"{c.cand} in every loop: {exc}")
            continue
        tracked = replace(
            again,
            rounds=c.tracked.rounds + again.rounds,
            slowdown=c.tracked.slowdown * again.slowdown,
        )
        settle = tracked.flights[first]["flight_time"]
        ratio = settle / phase_plane_bound(tracked.trajectory, limits.thrust_accel)
        beyond = bound_ratio is not None and ratio > bound_ratio
        return _Choice(c.cand, c.plan, tracked, c.opts, settle, ratio, beyond)
    return None
