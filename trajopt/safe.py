"""Collision-safe, dynamically feasible minimum snap: waypoint insertion, optimised times,
uniform time scaling to the limits, and a final check by the collision layer's rule.

The smooth polynomial cuts corners. Where a segment comes closer than the margin, a
waypoint is inserted at the midpoint of that straight path segment (which keeps the margin,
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
    GRAVITY,
    DynamicLimits,
    LimitReport,
    check_limits,
    scale_to_limits,
)
from quadlab.trajopt.qp.problem import MinDerivativeProblem
from quadlab.trajopt.qp.solve import solve
from quadlab.trajopt.time_allocation import optimize_times, trapezoidal_times
from quadlab.trajopt.trajectory import PiecewisePolynomial
from quadlab.trajopt.verify import verification_samples, verify_trajectory

ALLOCATIONS = ("distance", "trapezoidal", "optimized")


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

    def summary(self) -> dict:
        return {
            "duration": self.trajectory.duration,
            "segments": self.trajectory.num_segments,
            "inserted_waypoints": self.inserted,
            "iterations": self.iterations,
            "time_scale": self.time_scale,
            "allocation": self.allocation,
            "min_clearance": self.margin_check.min_clearance,
            "margin": self.margin_check.margin,
            "generation_time": self.generation_time,
            **self.report.as_dict(),
        }


def _times(
    wps: np.ndarray, allocation: str, limits: DynamicLimits, speed: float, weight: float
) -> np.ndarray:
    if allocation == "distance":
        return distance_over_speed(wps, speed)
    a_max = np.sqrt(max(limits.thrust_accel**2 - GRAVITY**2, 1e-6))
    trap = trapezoidal_times(wps, limits.max_speed, a_max)
    return trap if allocation == "trapezoidal" else optimize_times(wps, trap, weight)


def _violating_segments(
    world: World, traj: PiecewisePolynomial, margin: float, spacing: float
) -> np.ndarray:
    t, _ = verification_samples(traj, spacing)
    clr = np.asarray(points_clearance(traj.evaluate(t), world.obstacles))
    bad_t = t[clr < margin + spacing / 2]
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

    Raises:
        TrajoptError: the path itself is too close to an obstacle (says where), no clear
            trajectory after ``max_iterations`` rounds, or the limits cannot be met.
    """
    t_start = time.perf_counter()
    if allocation not in ALLOCATIONS:
        raise TrajoptError(f"unknown allocation {allocation!r} (expected one of {ALLOCATIONS})")
    limits = limits or DynamicLimits()
    wps = drop_repeated_points(np.asarray(path, dtype=float))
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
        times = _times(wps, allocation, limits, speed, weight)
        traj = solve(MinDerivativeProblem(wps, times, 4)).trajectory
        bad = _violating_segments(world, traj, margin, spacing)
        if len(bad) == 0:
            break
        if len(wps) + len(bad) > 4 * len(path) + 64:
            raise TrajoptError(
                f"no clear minimum-snap trajectory: {inserted} waypoints inserted and segments "
                f"{bad.tolist()} still come within {margin:g} m of an obstacle (the path leaves no "
                "room between its own clearance and the margin: plan with a larger margin)"
            )
        mids = 0.5 * (wps[bad] + wps[bad + 1])
        wps = np.insert(wps, bad + 1, mids, axis=0)
        inserted += len(bad)
    else:
        raise TrajoptError(
            f"no clear minimum-snap trajectory after {max_iterations} rounds ({inserted} waypoints inserted); "
            f"segments {bad.tolist()} still come within {margin:g} m of an obstacle"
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
            f"the final trajectory fails the margin check (clearance {final.min_clearance:.4f} m)"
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
    )
