"""The chain every command shares: plan, generate a trajectory, verify its margin."""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

from quadlab.experiments.kinds import KINDS
from quadlab.maps import MarginCheck, World
from quadlab.planners import NoPathError, PlanResult, plan
from quadlab.trajopt import (
    PiecewisePolynomial,
    SolverError,
    TrajoptError,
    constant_velocity,
    min_snap,
)
from quadlab.trajopt.limits import GRAVITY, DynamicLimits, check_limits
from quadlab.trajopt.phase_plane import phase_plane_bound
from quadlab.trajopt.safe import SafeTrajectory, safe_min_snap
from quadlab.trajopt.verify import verify_trajectory

if TYPE_CHECKING:
    from quadlab.control.vehicle import VehicleParams

TRACKING_ALLOWANCE = 0.05
"""m added to the flown margin for the optimised trajectory (the controller's tracking error
eats into the clearance); the planner keeps another PLANNING_SLACK so the polynomial has room."""
PLANNING_SLACK = 0.02
AGGRESSIVE_LIMITS = DynamicLimits(
    thrust_fraction=0.8, max_tilt=1.047, max_speed=6.0, max_body_rate=30.0
)
"""Limits of the optimised trajectories: 80 % of the Crazyflie's thrust, 60 degrees of tilt."""


def loop_limits(
    trackable_by: tuple[str, ...],
    limits: DynamicLimits = AGGRESSIVE_LIMITS,
    vehicle: VehicleParams | None = None,
) -> DynamicLimits:
    """``limits`` against the thrust ``vehicle`` (default the Crazyflie, ``CRAZYFLIE``) has
    in the loops that will fly: its rotors' full thrust (19.17 m/s^2 for the Crazyflie) in
    the direct loop, and in a firmware loop (``onboard:...``, ``offboard:...``) at most what
    the firmware's motor stage gets of it on its battery (``VehicleParams.firmware_ceiling``):
    where the collective command stops at 65535 per motor (offboard, onboard PID) a full
    command, 0.48 N, 16.0 m/s^2 for the 30 g Crazyflie; under onboard Mellinger or Lee the
    motors at full duty. The least of the loops' ceilings is taken, and the same thrust
    fraction of it.

    Raises:
        NotFlightReadyError: that fraction of the ceiling cannot hold the vehicle's weight
            (the drone is too weak, or its battery too low, for these limits).
    """
    from quadlab.control.firmware import firmware_max_thrust_accel
    from quadlab.control.flight_setup import FlightSetup
    from quadlab.control.vehicle import CRAZYFLIE
    from quadlab.experiments.flight_ready import NotFlightReadyError

    veh = vehicle or CRAZYFLIE
    ceiling = limits.max_thrust_accel if vehicle is None else veh.max_acceleration
    where, cure = "its rotors' full thrust", "a lighter drone, stronger motors or a fuller battery"
    for setup in dict.fromkeys(FlightSetup.parse(n) for n in trackable_by):
        if not setup.uses_firmware:
            continue
        fw = firmware_max_thrust_accel(veh, setup.collective_capped)
        if fw < ceiling:
            ceiling = fw
            if setup.collective_capped:
                where = f"a full firmware command on {veh.battery:.2f} V ({setup.name})"
                cure = (
                    "the firmware's battery compensation gives a full command what its own "
                    "curve gives at 3.08 V, whatever the battery: a lighter drone, stronger "
                    "motors, or a loop whose thrust is not capped (onboard Mellinger or Lee)"
                )
            else:
                where = f"full duty on {veh.battery:.2f} V ({setup.name})"
    if limits.thrust_fraction * ceiling <= GRAVITY:
        raise NotFlightReadyError(
            f"vehicle {veh.name} makes {ceiling:.2f} m/s^2 ({ceiling / GRAVITY:.2f} g) at "
            f"{where}: {limits.thrust_fraction:.0%} of it cannot hold its weight, so no "
            f"trajectory keeps the thrust limit ({cure} would)"
        )
    return replace(limits, max_thrust_accel=ceiling)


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

    def record(self) -> dict:
        """What a file of this trajectory records (``trajopt.trajectory_files``): quadlab's
        version, the kind, planner and margin, and the certificate of a flight-ready one
        (``control.scenarios.Certificate.record``; None for the other kinds)."""
        from quadlab.maps.version import quadlab_version

        return {
            "quadlab": quadlab_version(),
            "kind": self.kind,
            "planner": self.plan.method,
            "margin": self.check.margin,
            "keeps_margin": self.check.ok,
            "certificate": self.options.get("certificate"),
        }

    def summary(self) -> dict:
        """JSON-ready summary (duration, segments, generation time, peak speed, clearance;
        for the smooth kinds also the time-optimal bound along the path under ``limits``'
        thrust, ``trajopt.phase_plane``, and the duration over it; for a calibrated
        vehicle's trajectory ``peak_over_calibrated_speed``, its peak speed over the fastest
        the calibration's flights flew: above 1 the drone's model is extrapolated)."""
        limits = check_limits(self.trajectory, self.limits).as_dict()
        limits.update(speed_envelope(limits["peak_speed"], self.options.get("calibrated_speed")))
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
    vehicle: VehicleParams | None = None,
    spreads: dict | None = None,
    point_mass: bool = False,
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
        limits: DynamicLimits for ``optimize_time`` (default AGGRESSIVE_LIMITS, against the
            firmware's thrust ceiling when a firmware loop is named: ``loop_limits``).
        trackable_by: ``optimize_time`` only: the flight setups ("report", "rotorpy", or
            ``loop:controller`` such as "onboard:mellinger", "offboard:report";
            ``control.loops.FlightSetup``) of the scenario set the trajectory is certified
            across: the flight-ready trajectory of ``experiments.flight_ready`` (kind
            "min-snap-flight-ready"; its summary gives the certificate's worst scenario,
            the rounds, and the point-mass limit through the same corridor), or
            NotFlightReadyError.
        vehicle: ``optimize_time`` only: the drone the limits' thrust ceiling is taken of
            and the scenarios fly (``control.vehicle.VehicleParams``, e.g. a calibrated
            one: ``control.calibration.vehicle_params``; default the Crazyflie).
        spreads: ``trackable_by`` only: ScenarioSpec fields other than the setups (e.g. a
            calibration's thrust spread, ``VehicleFile.scenario_spreads``).
        point_mass: ``trackable_by`` only: also solve the point-mass limit through the
            trajectory's corridor (an IPOPT solve, 0.1-2 s: a figure to report against,
            not part of the answer) into the summary's ``point_mass_limit``.
        plan_options: passed to ``planners.plan`` (resolution, start, goal, ...).
    """
    if kind not in KINDS:
        raise TrajoptError(f"unknown trajectory kind {kind!r} (expected one of {KINDS})")
    if optimize_time and kind != "min-snap":
        raise TrajoptError("optimize_time applies to the min-snap kind only")
    if trackable_by and not optimize_time:
        raise TrajoptError("trackable_by applies with optimize_time only")
    if optimize_time:
        lim = limits or loop_limits(tuple(trackable_by), vehicle=vehicle)
        if not trackable_by:
            p, safe = optimized_trajectory(world, method, margin, lim, plan_options)
            return TrajectoryResult(
                "min-snap-optimized",
                p,
                safe.trajectory,
                safe.generation_time,
                safe.margin_check,
                _calibrated_speed(vehicle),
                limits=lim,
            )
        return flight_ready_result(
            world,
            method,
            margin,
            lim,
            tuple(trackable_by),
            plan_options,
            vehicle,
            spreads,
            point_mass,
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


def _calibrated_speed(vehicle: VehicleParams | None) -> dict:
    """A summary's ``calibrated_speed`` (m/s) of a calibrated ``vehicle``: the fastest its
    calibration's flights flew (``VehicleParams.calibrated_speed``); empty otherwise."""
    cs = None if vehicle is None else vehicle.calibrated_speed
    return {} if cs is None else {"calibrated_speed": cs}


def speed_envelope(peak_speed: float, calibrated_speed: float | None) -> dict:
    """``calibrated_speed`` and ``peak_over_calibrated_speed``: a trajectory's peak speed
    (m/s) over the fastest a calibrated vehicle's flights flew
    (``VehicleParams.calibrated_speed``; above 1 the drone's model is extrapolated); empty
    for a vehicle without one (None)."""
    if calibrated_speed is None:
        return {}
    return {
        "calibrated_speed": calibrated_speed,
        "peak_over_calibrated_speed": peak_speed / calibrated_speed,
    }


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


def optimized_trajectory(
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


def _point_mass_limit(boxes: object, traj: PiecewisePolynomial, thrust_accel: float) -> dict:
    """The point-mass limit through the corridor ``boxes`` (S, 6) between ``traj``'s ends at
    ``thrust_accel`` m/s^2: ``point_mass_limit`` (s) and the duration over it, or why IPOPT
    gave none (``point_mass_error``; a figure to report against, its failure not raised)."""
    from quadlab.trajopt.spatiotemporal.ipopt_backend import solve_point_mass
    from quadlab.trajopt.spatiotemporal.point_mass import PointMassProblem

    problem = PointMassProblem(
        boxes, traj.evaluate(0.0), traj.evaluate(traj.duration), thrust_accel
    )
    try:
        try:
            # from the trajectory's joins at bang-bang times: the same optimum as from the
            # trajectory itself on the maps measured, in 0.1-2 s where that start took up
            # to 25 s (maze_2022_3 across the lab's loops; generated maze 5: 9.7 s) or
            # was called infeasible by IPOPT's restoration phase
            pm = solve_point_mass(problem, joins=traj.joins)
        except SolverError:
            pm = solve_point_mass(problem, start_from=traj)
    except SolverError as exc:
        return {
            "point_mass_limit": None,
            "duration_over_point_mass": None,
            "point_mass_error": str(exc),
        }
    return {
        "point_mass_limit": pm.duration,
        "duration_over_point_mass": traj.duration / pm.duration,
    }


def flight_ready_result(
    world: World,
    method: str,
    margin: float,
    limits: DynamicLimits,
    setups: tuple[str, ...],
    plan_options: dict,
    vehicle: VehicleParams | None = None,
    spreads: dict | None = None,
    point_mass: bool = False,
) -> TrajectoryResult:
    """The flight-ready trajectory across ``setups``' scenario set (with ``spreads``, flown
    by ``vehicle``: ``experiments.flight_ready``) as a TrajectoryResult; its summary adds the
    certificate, the rounds, the optimiser's ``iterations`` over them, ``timings_s`` (guide,
    corridor, optimisation, certification, limit) and, with ``point_mass``, the point-mass
    limit through the trajectory's own corridor (``trajopt.spatiotemporal.point_mass``;
    ``point_mass_limit`` with the duration over it: the corridor's limit, not the best over
    every route, which can be 2-16 % lower)."""
    from quadlab.control.scenarios import ScenarioSpec
    from quadlab.experiments.flight_ready import flight_ready_trajectory

    opts = {k: v for k, v in plan_options.items() if v is not None}
    spec = ScenarioSpec(setups=setups, **(spreads or {}))
    fr = flight_ready_trajectory(
        world, margin, limits, spec, method=method, vehicle=vehicle, **opts
    )
    traj = fr.solution.trajectory
    options = {
        **fr.summary(),
        "scenario_setups": list(setups),
        "certificate": fr.certificate.record(),
    }
    t0 = time.perf_counter()
    if point_mass:
        options.update(_point_mass_limit(fr.boxes, traj, limits.thrust_accel))
    limit_time = time.perf_counter() - t0 if point_mass else 0.0
    options["timings_s"] = {**fr.timings(), "limit": limit_time}
    options.update(_calibrated_speed(vehicle))
    return TrajectoryResult(
        "min-snap-flight-ready",
        fr.plan,
        traj,
        fr.optimisation_time + fr.certification_time,
        verify_trajectory(world, traj, margin),
        options,
        fr.limits,
    )
