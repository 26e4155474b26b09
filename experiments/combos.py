"""One map x planner x trajectory combination, run end to end into a result row.

A row never raises: a combination that fails (no path, no clear trajectory, a simulator
crash) becomes a row with ``success`` False and its ``reason``.
"""

from __future__ import annotations

import time
import traceback
from dataclasses import dataclass
from typing import Any

import numpy as np
from quadlab.control import CRAZYFLIE, GRAVITY, VehicleParams, simulate
from quadlab.experiments.pipeline import AGGRESSIVE_LIMITS, flight_problem, make_trajectory
from quadlab.maps import load_world
from quadlab.maps.errors import QuadlabError
from quadlab.trajopt.limits import check_limits
from quadlab.trajopt.phase_plane import phase_plane_bound

KIND_NOTES = {
    "constant-velocity": "the report's: the dense path at constant speed, uncertified",
    "min-snap": "a naive baseline: minimum snap through the shortcut waypoints, uncertified; "
    "it cuts corners, so failures are expected",
    "min-snap-optimized": "collision-safe and within the limits, uncertified: the flight's "
    "tracking error can still break the margin",
    "min-snap-flight-ready": "certified, for the set in its rows' certified_for",
}
"""What each trajectory kind is, for compare's summary: which failures to expect."""
FLIGHT_READY_SETUPS = ("report",)
"""The controller compare's flight-ready trajectories are certified across: the one compare
flies them with (``quadlab trajectory --optimize-time`` certifies across the lab's firmware
loops too, where they are installed)."""
ROW_KEYS = (
    "map",
    "planner",
    "trajectory",
    "success",
    "status",
    "reason",
    "flight_time",
    "flight_distance",
    "planning_time",
    "trajectory_time",
    "min_clearance",
    "max_tracking_error",
    "rms_tracking_error",
    "peak_thrust_ratio",
    "duration",
    "path_length",
    "topp_ratio",
    "sim_wall_time",
    "certified_for",
)


@dataclass(frozen=True)
class Combination:
    """What to run: a map (bundled name or path), planner, trajectory kind and settings
    (``vehicle``: the drone flown and planned for, default the Crazyflie; ``spreads``: the
    scenario set's ranges its calibration measured, as (field, value) pairs)."""

    map: str
    planner: str
    trajectory: str
    margin: float = 0.25
    speed: float = 1.0
    seed: int = 0
    time_limit: float = 1.0
    topp: bool = True
    vehicle: VehicleParams | None = None
    spreads: tuple[tuple[str, float], ...] = ()

    @property
    def key(self) -> tuple[str, str, str]:
        return (self.map, self.planner, self.trajectory)


def _blank(c: Combination) -> dict[str, Any]:
    row: dict[str, Any] = dict.fromkeys(ROW_KEYS)
    row.update(map=c.map, planner=c.planner, trajectory=c.trajectory, success=False)
    if c.trajectory == "min-snap-flight-ready":  # the set its certificate is for
        row["certified_for"] = ",".join(FLIGHT_READY_SETUPS)
    return row


def run_combination(c: Combination, keep: dict[str, Any] | None = None) -> dict[str, Any]:
    """Plan, generate, verify, simulate and evaluate one combination; returns its row.

    Args:
        c: the combination.
        keep: if a dict is given, the world, plan, trajectory and flight log are stored in it
            (for figures in this process).
    """
    row = _blank(c)
    t0 = time.perf_counter()
    try:
        world = load_world(c.map)
        optimized = c.trajectory in ("min-snap-optimized", "min-snap-flight-ready")
        res = make_trajectory(
            world,
            "min-snap" if optimized else c.trajectory,
            method=c.planner,
            speed=c.speed,
            margin=c.margin,
            optimize_time=optimized,
            trackable_by=FLIGHT_READY_SETUPS if c.trajectory == "min-snap-flight-ready" else (),
            vehicle=c.vehicle,
            spreads=dict(c.spreads) or None,
            seed=c.seed,
            time_limit=c.time_limit,
        )
        vehicle = c.vehicle or CRAZYFLIE
        # thrust as a share of the flown drone's rotors (the direct loop compare flies):
        # the ratio against AGGRESSIVE_LIMITS' 19.17 m/s^2 over how much stronger it is
        stronger = vehicle.max_acceleration / AGGRESSIVE_LIMITS.max_thrust_accel
        thrust_accel = AGGRESSIVE_LIMITS.thrust_fraction * vehicle.max_acceleration
        # contact at the combination's own margin: a row's verdict follows its margin
        log = simulate(res.trajectory, world, robot_radius=c.margin, vehicle=vehicle)
        s = log.summary()
        problem = flight_problem(s, c.margin)
        row.update(
            success=problem is None,
            status=s["status"],
            flight_time=s["flight_time"],
            flight_distance=s["flight_distance"],
            planning_time=res.plan.planning_time,
            trajectory_time=res.generation_time,
            min_clearance=s["min_clearance"],
            max_tracking_error=s["max_tracking_error"],
            rms_tracking_error=s["rms_tracking_error"],
            sim_wall_time=s["sim_wall_time"],
            peak_thrust_ratio=check_limits(res.trajectory, AGGRESSIVE_LIMITS).peak_thrust_ratio
            / stronger,
            duration=res.trajectory.duration,
            path_length=res.plan.length,
        )
        if not res.check.ok:
            row["reason"] = (
                f"trajectory comes within {res.check.min_clearance:.3f} m of an obstacle"
            )
        else:
            row["reason"] = problem
        topp = c.topp and thrust_accel > GRAVITY and c.trajectory.startswith("min-snap")
        if topp and np.isfinite(s["flight_time"]):
            row["topp_ratio"] = s["flight_time"] / phase_plane_bound(res.trajectory, thrust_accel)
        if keep is not None:
            keep.update(world=world, result=res, log=log)
    except QuadlabError as exc:
        row.update(status="failed", reason=str(exc).splitlines()[0])
    except Exception as exc:  # a crash in a component becomes a failed row, the run goes on
        row.update(
            status="crashed",
            reason=f"{type(exc).__name__}: {exc}".splitlines()[0],
            traceback=traceback.format_exc(limit=3),
        )
    row["wall_time"] = time.perf_counter() - t0
    return {k: (float(v) if isinstance(v, np.floating) else v) for k, v in row.items()}
