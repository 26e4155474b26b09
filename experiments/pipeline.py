"""The chain every command shares: plan, generate a trajectory, verify its margin."""

from __future__ import annotations

import time
from dataclasses import dataclass

from quadlab.maps import MarginCheck, World
from quadlab.planners import PlanResult, plan
from quadlab.trajopt import PiecewisePolynomial, TrajoptError, constant_velocity, min_snap
from quadlab.trajopt.verify import verify_trajectory

KINDS = ("constant-velocity", "min-snap")
"""Trajectory kinds: the report's constant velocity on the dense path; minimum snap on the
shortcut waypoints (distance / speed times)."""


@dataclass(frozen=True)
class TrajectoryResult:
    """A planned path, the trajectory generated along it and its margin check."""

    kind: str
    plan: PlanResult
    trajectory: PiecewisePolynomial
    generation_time: float
    check: MarginCheck

    def summary(self) -> dict:
        """JSON-ready summary (duration, segments, generation time, peak speed, clearance)."""
        return {
            "kind": self.kind,
            "planner": self.plan.method,
            "duration": self.trajectory.duration,
            "segments": self.trajectory.num_segments,
            "generation_time": self.generation_time,
            "planning_time": self.plan.planning_time,
            "peak_speed": self.trajectory.max_speed(),
            "min_clearance": self.check.min_clearance,
            "margin": self.check.margin,
            "keeps_margin": self.check.ok,
        }


def make_trajectory(
    world: World,
    kind: str = "constant-velocity",
    *,
    method: str = "astar",
    speed: float = 1.0,
    margin: float = 0.25,
    **plan_options: object,
) -> TrajectoryResult:
    """Plan with ``method`` and build a trajectory of ``kind`` at ``speed`` m/s."""
    if kind not in KINDS:
        raise TrajoptError(f"unknown trajectory kind {kind!r} (expected one of {KINDS})")
    shortcut = kind != "constant-velocity"
    p = plan(world, method=method, margin=margin, shortcut=shortcut, **plan_options)
    t0 = time.perf_counter()
    traj = (
        constant_velocity(p.path, speed)
        if kind == "constant-velocity"
        else min_snap(p.path, speed=speed)
    )
    gen = time.perf_counter() - t0
    return TrajectoryResult(kind, p, traj, gen, verify_trajectory(world, traj, margin))
