"""``quadlab fly MAP [planner and trajectory options | --trajectory FILE] [--loop L]
[--controller C] [--json] [--plot OUT.png]``: fly a trajectory in simulation, in any of the
lab's loops (``control.loops``)."""

from __future__ import annotations

import argparse
import sys

from quadlab.experiments.cli.plan import (
    add_planner_options,
    add_relative_option,
    add_trajectory_options,
    read_trajectory_file,
    trajectory_from_args,
    vehicle_from_args,
)
from quadlab.experiments.results import strict_json


def add_loop_options(p: argparse.ArgumentParser) -> None:
    """Options that choose the loop a flight is flown in (``setup_from_args``)."""
    from quadlab.control.firmware import FIRMWARE_CONTROLLERS
    from quadlab.control.flight_setup import GROUND_CONTROLLERS, LOOPS

    p.add_argument(
        "--loop",
        default="direct",
        choices=LOOPS,
        help="direct: quadlab's controller commands the rotors; offboard: it sends thrust and "
        "attitude over the radio link to the firmware's attitude controller; onboard: the "
        "trajectory is uploaded as pieces and tracked by a firmware controller",
    )
    p.add_argument(
        "--controller",
        default=None,
        choices=GROUND_CONTROLLERS + FIRMWARE_CONTROLLERS,
        help="direct/offboard: report (default) or rotorpy; onboard: mellinger (default), "
        "lee, brescianini or pid",
    )
    p.add_argument(
        "--firmware-controller",
        default="mellinger",
        choices=FIRMWARE_CONTROLLERS,
        help="offboard: the firmware's attitude controller (default mellinger)",
    )
    p.add_argument("--link-rate", type=float, default=100.0, help="offboard: setpoints per s")
    p.add_argument("--latency", type=float, default=0.015, help="offboard: link latency, s")
    p.add_argument("--drop-rate", type=float, default=0.0, help="offboard: share of lost packets")


def setup_from_args(args: argparse.Namespace):
    """The ``control.loops.FlightSetup`` of ``add_loop_options``' options."""
    from quadlab.control.flight_setup import FlightSetup, Link

    controller = args.controller or ("mellinger" if args.loop == "onboard" else "report")
    link = Link(args.link_rate, args.latency, args.drop_rate)
    return FlightSetup(args.loop, controller, args.firmware_controller, link)


def uncertified_warning(record: dict | None, setup: str, source: str) -> str:
    """One warning line when a trajectory file records a certificate whose scenario set
    does not hold the ``setup`` (a ``FlightSetup`` name) it is about to be flown in; '' when
    it does, or when the file records none."""
    from quadlab.control.flight_setup import FlightSetup

    cert = (record or {}).get("certificate")
    if not isinstance(cert, dict) or not cert.get("setups"):
        return ""
    names = {FlightSetup.parse(n).name for n in cert["setups"]}
    if FlightSetup.parse(setup).name in names:
        return ""
    return (
        f"quadlab: warning: {source} was certified for {', '.join(cert['setups'])} at "
        f"{cert.get('margin')} m, not for {setup}; to know, certify it: quadlab certify MAP "
        f"--trajectory {source} --trackable-by {setup}"
    )


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``fly`` command."""
    p = sub.add_parser(
        "fly",
        help="plan, generate and fly a trajectory in simulation (or fly a trajectory file)",
    )
    add_planner_options(p)
    add_trajectory_options(p)
    p.add_argument(
        "--trajectory",
        default=None,
        metavar="FILE",
        help="fly this trajectory file (an exchange CSV or a Crazyflie piece file, told by its "
        "header) instead of planning one; a warning says when the loop is not one the file "
        "records it was certified for",
    )
    add_relative_option(p)
    add_loop_options(p)
    p.add_argument("--robot-radius", type=float, default=0.25, help="collision radius, m")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", default=None, help="PNG of the planned, commanded and flown paths")
    p.set_defaults(func=_fly)


def _fly(args: argparse.Namespace) -> int:
    from quadlab.control.loops import fly
    from quadlab.control.vehicle import CRAZYFLIE
    from quadlab.experiments.pipeline import loop_limits
    from quadlab.maps import load_world
    from quadlab.trajopt.phase_plane import phase_plane_bound

    setup = setup_from_args(args)  # bad loop settings are refused before any planning
    vehicle, _ = vehicle_from_args(args)
    if args.trajectory:
        world = load_world(args.map)
        traj, record = read_trajectory_file(args, world)
        path, kind, planner = traj.evaluate(traj.breaks), "file", None
        out: dict = {"trajectory_file": args.trajectory, "relative": args.relative}
        outside = uncertified_warning(record, setup.name, args.trajectory)
        if outside:
            print(outside, file=sys.stderr)
            out["warning"] = outside
        thrust = loop_limits((setup.name,), vehicle=vehicle).thrust_accel  # the loop's own
        bound = phase_plane_bound(traj, thrust) if traj.degree >= 3 else None
    else:
        world, res = trajectory_from_args(args)
        traj, path, kind, planner = res.trajectory, res.plan.path, res.kind, res.plan.method
        out = {
            "planning_time": res.plan.planning_time,
            "trajectory_time": res.generation_time,
            "trajectory_keeps_margin": res.check.ok,
        }
        bound = res.summary().get("time_optimal_bound")  # the smooth kinds only
    log = fly(traj, world, setup, vehicle=vehicle or CRAZYFLIE, robot_radius=args.robot_radius)
    out = {
        **log.summary(),
        **out,
        "kind": kind,
        "planner": planner,
        **setup.describe(),
        "nan_outputs": log.info.get("nan_outputs", 0),
        "vehicle": args.vehicle,
        "battery": None if vehicle is None else vehicle.battery,
    }
    for k in ("uploaded_pieces", "dropped_packets"):
        if k in log.info:
            out[k] = log.info[k]
    if bound is not None:
        out.update(time_optimal_bound=bound, flight_over_bound=log.flight_time / bound)
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        from quadlab.experiments.figures import flight_figure

        flight_figure(
            world, path, traj, log, f"{world.name}: {kind} via {planner}, {setup.name}"
        ).savefig(args.plot, dpi=110)
    if args.json:
        print(strict_json(out))
    else:
        print(
            f"{world.name} {kind} via {planner}, {setup.name}: {log.status}, flight time "
            f"{log.flight_time:.2f} s, min clearance {log.min_clearance:.3f} m, max tracking "
            f"error {out['max_tracking_error']:.3f} m"
            + (f", {out['flight_over_bound']:.2f}x the time-optimal bound" if bound else "")
        )
    return 0 if out["success"] else 1
