"""``quadlab plan MAP [--method M] [--resolution R] [--margin M] ... [--json]``."""

from __future__ import annotations

import argparse
import json

import numpy as np
from quadlab.maps import load_world
from quadlab.planners.methods import METHODS


def add_planner_options(p: argparse.ArgumentParser) -> None:
    """Options shared by every command that plans (plan, trajectory, fly, ...)."""
    p.add_argument("map", metavar="MAP", help="bundled map name or JSON path")
    p.add_argument("--method", "--planner", dest="method", default="astar", choices=METHODS)
    p.add_argument("--resolution", type=float, default=0.11, help="grid voxel size, m")
    p.add_argument("--margin", type=float, default=0.25, help="obstacle clearance, m")
    p.add_argument("--time-limit", type=float, default=1.0, help="OMPL planning time, s")
    p.add_argument("--seed", type=int, default=None, help="OMPL random seed")
    p.add_argument("--altitude-weight", type=float, default=0.0, help="low-altitude cost, 1/m")
    p.add_argument(
        "--clearance-weight",
        type=float,
        default=None,
        help="wide-berth cost, 1/m: keep --preferred-clearance where the map has room "
        "(default 0; --trackable-by tries its own settings unless this is given)",
    )
    p.add_argument("--preferred-clearance", type=float, default=0.6, help="wide-berth clearance, m")
    p.add_argument("--start", type=float, nargs=3, metavar=("X", "Y", "Z"), default=None)
    p.add_argument("--goal", type=float, nargs=3, metavar=("X", "Y", "Z"), default=None)


def plan_options(args: argparse.Namespace) -> dict:
    """The planner options of ``add_planner_options`` as keyword arguments of ``plan``."""
    opts = {
        "resolution": args.resolution,
        "time_limit": args.time_limit,
        "seed": args.seed,
        "altitude_weight": args.altitude_weight,
        "start": args.start,
        "goal": args.goal,
    }
    if args.clearance_weight is not None:
        opts["clearance_weight"] = args.clearance_weight
        opts["preferred_clearance"] = args.preferred_clearance
    return opts


def trackable_names(option: str | None, optimize_time: bool) -> tuple[str, ...]:
    """Flight setups for ``--trackable-by``: by default with ``--optimize-time`` the loops
    the lab flies (``control.scenarios.default_setups``: quadlab's controller in the direct
    loop, and the firmware's LAB_LOOPS when cffirmware is installed; the trajectories the
    lab flies are certified by flying them); none for 'none'."""
    from quadlab.control.scenarios import parse_setups

    if option is None and not optimize_time:
        return ()
    return parse_setups(option)


def add_trajectory_options(p: argparse.ArgumentParser, kind: bool = True) -> None:
    """Options of the commands that build a trajectory (trajectory, fly)."""
    from quadlab.experiments.kinds import KINDS

    if kind:
        p.add_argument("--kind", default="constant-velocity", choices=KINDS)
        p.add_argument(
            "--optimize-time",
            action="store_true",
            help="min-snap: collision-safe, time-optimised, scaled to the Crazyflie's limits",
        )
    p.add_argument(
        "--trackable-by",
        default=None,
        metavar="NAMES",
        help="with --optimize-time: comma-separated controllers (report, rotorpy) or "
        "loop:controller names (onboard:mellinger, onboard:lee, offboard:report, ...) of the "
        "scenario set (rates, model errors, motor lag, gusts, noise) the trajectory is "
        "certified across (default: the lab's loops, report and, with the firmware bindings "
        "installed, onboard:mellinger and offboard:report). Flying a standard SE(3) "
        "controller without angular-rate feed-forward (a course's, RotorPy's SE3Control)? "
        "Name rotorpy: the lab's set does not cover it. The flight-ready trajectory is "
        "optimised against their tracking budget and tightened where a flight falls short, "
        "or the command says why none is; 'none': the optimised trajectory, uncertified",
    )
    p.add_argument("--speed", type=float, default=1.0, help="m/s")
    add_vehicle_options(p)


def add_vehicle_options(p: argparse.ArgumentParser) -> None:
    """``--vehicle`` and ``--battery`` (``vehicle_from_args``)."""
    p.add_argument(
        "--vehicle",
        default=None,
        metavar="V.json",
        help="the drone: a vehicle file from 'quadlab calibrate' (its mass and thrust curve; "
        "its flights' thrust spread sets the scenario set's) or a JSON object of "
        "control.vehicle.VehicleParams fields; default the Crazyflie 2.x model",
    )
    p.add_argument(
        "--battery",
        type=float,
        default=None,
        metavar="V",
        help="battery voltage the thrust ceiling is taken at (through the firmware's battery "
        "compensation; default: the least a calibrated vehicle's flights flew at, else 3.7 V)",
    )


def vehicle_from_args(args: argparse.Namespace):
    """(VehicleParams or None, scenario spreads) of ``--vehicle`` and ``--battery``: None for
    the default vehicle on the default battery."""
    from quadlab.control.errors import ControlError
    from quadlab.experiments.cli import UsageError

    path, battery = getattr(args, "vehicle", None), getattr(args, "battery", None)
    if path is None and battery is None:
        return None, {}
    if path is None:
        from quadlab.control.vehicle import CRAZYFLIE

        try:
            return CRAZYFLIE.with_changes(battery=battery), {}
        except ControlError as exc:
            raise UsageError(f"--battery {battery:g}: {exc}") from None
    from quadlab.control.calibration import vehicle_params

    return vehicle_params(path, battery)


def extrapolated(summary: dict) -> str:
    """The words for a trajectory faster than its calibrated vehicle's flights flew
    (``pipeline.speed_envelope``'s figures in ``summary``), or "" when it is not."""
    ratio = summary.get("peak_over_calibrated_speed")
    if ratio is None or ratio <= 1.0:
        return ""
    return (
        f"peak speed {ratio:.1f}x the fastest the vehicle's calibration flights flew "
        f"({summary['calibrated_speed']:.2f} m/s): the drone's model is extrapolated there"
    )


def add_relative_option(p: argparse.ArgumentParser) -> None:
    """``--relative``: a --trajectory file flown from where the vehicle is."""
    p.add_argument(
        "--relative",
        action="store_true",
        help="with --trajectory: move the pieces to begin where the vehicle waits, --start or "
        "the map's start (as the firmware's high-level commander starts a trajectory with "
        "relative=True; Crazyswarm's figure8.csv begins at the origin, at z = 0)",
    )


def read_trajectory_file(args: argparse.Namespace, world):
    """(trajectory, record) of ``--trajectory`` (``trajectory_files.read_trajectory_and_record``),
    moved with ``--relative`` to begin at ``--start`` or the map's start."""
    from quadlab.trajopt.trajectory_files import read_trajectory_and_record

    traj, record = read_trajectory_and_record(args.trajectory)
    if getattr(args, "relative", False):
        start = world.start if getattr(args, "start", None) is None else args.start
        if start is None:
            from quadlab.experiments.cli import UsageError

            raise UsageError(f"--relative: the map {world.name} has no start (give --start)")
        traj = traj.translated(np.asarray(start, dtype=float) - traj.evaluate(0.0))
    return traj, record


def trajectory_from_args(
    args: argparse.Namespace, kind: str | None = None, optimize_time: bool | None = None
):
    """(world, TrajectoryResult) for the command's options (NoPathError goes to the CLI)."""
    from quadlab.experiments.pipeline import make_trajectory

    if getattr(args, "relative", False):
        from quadlab.experiments.cli import UsageError

        raise UsageError("--relative applies to a --trajectory file only")
    vehicle, spreads = vehicle_from_args(args)
    world = load_world(args.map)
    optimize = args.optimize_time if optimize_time is None else optimize_time
    res = make_trajectory(
        world,
        kind or args.kind,
        method=args.method,
        speed=args.speed,
        margin=args.margin,
        optimize_time=optimize,
        trackable_by=trackable_names(args.trackable_by, optimize),
        vehicle=vehicle,
        spreads=spreads or None,
        point_mass=getattr(args, "limit", False),
        **plan_options(args),
    )
    return world, res


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``plan`` command."""
    p = sub.add_parser("plan", help="plan a collision-free path")
    add_planner_options(p)
    p.add_argument("--shortcut", action="store_true", help="prune to line-of-sight waypoints")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_plan)


def _plan(args: argparse.Namespace) -> int:
    from quadlab.planners import plan

    o = plan_options(args)
    r = plan(
        load_world(args.map),
        o.pop("start"),
        o.pop("goal"),
        method=args.method,
        margin=args.margin,
        shortcut=args.shortcut,
        **o,
    )
    if args.json:
        print(json.dumps(r.to_dict()))
    else:
        exp = "" if r.expanded is None else f", {r.expanded} nodes expanded"
        print(
            f"{r.method}: {len(r.path)} points, {r.length:.3f} m, min clearance "
            f"{r.min_clearance:.3f} m (margin {r.margin:g}), {r.planning_time * 1e3:.1f} ms{exp}"
        )
    return 0
