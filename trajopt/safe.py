"""Collision-safe, dynamically feasible minimum snap (or jerk): waypoint insertion, optimised
times, uniform time scaling to the limits, and a final check by the collision layer's rule.

The smooth polynomial cuts corners (and may bulge out of the world's bounds). Where a
segment comes closer than the margin or leaves the bounds, a waypoint is inserted at the
midpoint of that straight path segment (which keeps the margin,
since the planner's path does), and the trajectory is solved again (Richter, Bry & Roy,
2013), until the sampling rule passes. Segment times follow the chosen allocation; a uniform
time scaling then makes every dynamic limit hold (the geometry, and so the clearance, does
not change under it), and both checks run again on the final trajectory.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from quadlab.maps import CollisionChecker, MarginCheck, World
from quadlab.maps.clearance import points_clearance
from quadlab.trajopt.errors import TrajoptError
from quadlab.trajopt.generators import distance_over_speed, drop_repeated_points
from quadlab.trajopt.limits import (
    DynamicLimits,
    LimitReport,
    check_limits,
    scale_to_limits,
)
from quadlab.trajopt.qp.problem import MinDerivativeProblem
from quadlab.trajopt.qp.solve import solve
from quadlab.trajopt.time_allocation import optimize_times, trapezoidal_times_within
from quadlab.trajopt.trajectory import PiecewisePolynomial
from quadlab.trajopt.verify import verification_samples, verify_trajectory

ALLOCATIONS = ("distance", "trapezoidal", "optimized")
ORDERS = {3: "jerk", 4: "snap"}
"""Derivative orders the objective may minimise: 4 (minimum snap, the default) or 3 (minimum
jerk: its solution is C^4 at the waypoints too, and a controller without angular-rate
feedforward, whose tracking error is about its lag x jerk / position gain, follows it
closer)."""


@dataclass(frozen=True, eq=False)
class SafeTrajectory:
    """A trajectory that keeps its margin and its limits, and how it was made.

    Attributes:
        trajectory: the final PiecewisePolynomial.
        waypoints: (K, 3) the waypoints it passes (the path's plus inserted ones).
        margin_check: the final margin check (sampling rule, ok is True).
        limits: the limits; report: the final peaks (ok is True).
        time_scale: the uniform factor applied at the end (> 1 slower, < 1 faster).
        inserted: waypoints inserted; iterations: solve-and-check rounds.
        allocation: the time allocation used; generation_time: s.
        order: the derivative order minimised (see ORDERS).
    """

    trajectory: PiecewisePolynomial
    waypoints: np.ndarray
    margin_check: MarginCheck
    limits: DynamicLimits
    report: LimitReport
    time_scale: float
    inserted: int
    iterations: int
    allocation: str
    generation_time: float
    order: int = 4

    def summary(self) -> dict:
        return {
            "duration": self.trajectory.duration,
            "segments": self.trajectory.num_segments,
            "inserted_waypoints": self.inserted,
            "iterations": self.iterations,
            "time_scale": self.time_scale,
            "allocation": self.allocation,
            "objective": f"min-{ORDERS[self.order]}",
            "min_clearance": self.margin_check.min_clearance,
            "margin": self.margin_check.margin,
            "generation_time": self.generation_time,
            **self.report.as_dict(),
        }


def _times(
    wps: np.ndarray, allocation: str, limits: DynamicLimits, speed: float, weight: float, r: int
) -> np.ndarray:
    if allocation == "distance":
        return distance_over_speed(wps, speed)
    trap = trapezoidal_times_within(wps, limits)
    return trap if allocation == "trapezoidal" else optimize_times(wps, trap, weight, r)


def with_approach(path: np.ndarray, distance: float) -> np.ndarray:
    """(N or N + 1, 3) ``path`` with a waypoint ``distance`` m before its last point on its
    last segment, if that segment is longer than 1.5 x ``distance`` (the point lies on the
    segment, so the path keeps whatever clearance it had). A controller that lags its
    reference overshoots the goal less when the stop is made along a straight line."""
    if not (np.isfinite(distance) and distance >= 0):
        raise TrajoptError(f"approach must be a distance >= 0 m, got {distance}")
    p = np.asarray(path, dtype=float)
    if distance == 0 or len(p) < 2:
        return p
    d = p[-2] - p[-1]
    length = float(np.linalg.norm(d))
    if length <= 1.5 * distance:
        return p
    return np.insert(p, len(p) - 1, p[-1] + d * (distance / length), axis=0)


def _violating_segments(
    world: World, traj: PiecewisePolynomial, margin: float, spacing: float
) -> np.ndarray:
    t, _ = verification_samples(traj, spacing)
    pts = traj.evaluate(t)
    clr = np.asarray(points_clearance(pts, world.obstacles))
    bad_t = t[(clr < margin + spacing / 2) | ~np.asarray(world.contains(pts))]
    seg = np.clip(np.searchsorted(traj.breaks, bad_t, side="right") - 1, 0, traj.num_segments - 1)
    return np.unique(seg)


def safe_min_snap(
    world: World,
    path: np.ndarray,
    margin: float = 0.25,
    limits: DynamicLimits | None = None,
    *,
    allocation: str = "optimized",
    speed: float = 1.0,
    weight: float = 1.0,
    scale: bool = True,
    max_iterations: int = 30,
    spacing: float = 0.01,
    order: int = 4,
    approach: float = 0.0,
) -> SafeTrajectory:
    """Minimum snap through ``path`` that keeps ``margin`` (m) and the dynamic limits.

    Args:
        world: the World.
        path: (N, 3) waypoints whose straight segments keep ``margin`` (a planner's path).
        margin: clearance the trajectory must keep, m.
        limits: DynamicLimits (default: the Crazyflie's with 60 % of full thrust).
        allocation: "distance" (the report's, at ``speed``), "trapezoidal" or "optimized".
        speed: m/s for the distance allocation.
        weight: snap-cost weight of the optimised allocation.
        scale: finish with the uniform time scaling to the limits (else only check them).
        max_iterations: insertion rounds before giving up.
        spacing: curve length between verification samples, m.
        order: derivative order minimised, 4 (snap) or 3 (jerk); see ORDERS.
        approach: m; a waypoint this far before the goal on the path's last straight
            segment (if it is longer than 1.5 x ``approach``), so the trajectory stops
            along a straight line (see ``with_approach``); 0 for none.

    Raises:
        TrajoptError: the path itself is too close to an obstacle (says where), no clear
            trajectory after ``max_iterations`` rounds, or the limits cannot be met.
    """
    t_start = time.perf_counter()
    if allocation not in ALLOCATIONS:
        raise TrajoptError(f"unknown allocation {allocation!r} (expected one of {ALLOCATIONS})")
    if order not in ORDERS:
        raise TrajoptError(f"order must be one of {sorted(ORDERS)} (jerk, snap), got {order!r}")
    limits = limits or DynamicLimits()
    wps = with_approach(drop_repeated_points(np.asarray(path, dtype=float)), approach)
    seg_clr = world.segment_clearance(wps[:-1], wps[1:]) if len(wps) > 1 else np.array([np.inf])
    if seg_clr.min() < margin:
        i = int(np.argmin(seg_clr))
        raise TrajoptError(
            f"the path segment {i} from {wps[i].round(3).tolist()} to {wps[i + 1].round(3).tolist()} comes "
            f"within {seg_clr[i]:.3f} m of an obstacle, less than the margin {margin:g} m: no free corridor"
        )
    checker = CollisionChecker(world)
    inserted = 0
    it = 0
    for it in range(1, max_iterations + 1):  # noqa: B007 - reported below
        times = _times(wps, allocation, limits, speed, weight, order)
        traj = solve(MinDerivativeProblem(wps, times, order)).trajectory
        bad = _violating_segments(world, traj, margin, spacing)
        if len(bad) == 0:
            break
        if len(wps) + len(bad) > 4 * len(path) + 64:
            raise TrajoptError(
                f"no clear minimum-snap trajectory: {inserted} waypoints inserted and segments "
                f"{bad.tolist()} still come within {margin:g} m of an obstacle or leave the bounds (the path leaves no "
                "room between its own clearance and the margin: plan with a larger margin)"
            )
        mids = 0.5 * (wps[bad] + wps[bad + 1])
        wps = np.insert(wps, bad + 1, mids, axis=0)
        inserted += len(bad)
    else:
        raise TrajoptError(
            f"no clear minimum-snap trajectory after {max_iterations} rounds ({inserted} waypoints inserted); "
            f"segments {bad.tolist()} still come within {margin:g} m of an obstacle or leave the bounds"
        )
    factor = 1.0
    if scale:
        traj, factor = scale_to_limits(traj, limits)
    report = check_limits(traj, limits)
    if not report.ok:
        raise TrajoptError(
            f"the trajectory breaks its limits: {'; '.join(report.violations)} (use scale=True)"
        )
    final = verify_trajectory(world, traj, margin, spacing, checker)
    if not final.ok:  # never return an unchecked trajectory
        raise TrajoptError(
            f"the final trajectory fails the margin check (clearance {final.min_clearance:.4f} m, "
            f"{final.outside_bounds} samples outside the bounds)"
        )
    return SafeTrajectory(
        traj,
        wps,
        final,
        limits,
        report,
        factor,
        inserted,
        it,
        allocation,
        time.perf_counter() - t_start,
        order,
    )
