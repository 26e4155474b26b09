"""``quadlab certify MAP [planner and trajectory options | --trajectory FILE] [--scenarios
FILE] [--json]``: fly a trajectory across the scenario set (``control.scenarios``) and say
whether it is flight-ready (exit 0) or not (exit 1), with the worst scenario."""

from __future__ import annotations

import argparse

from quadlab.experiments.cli.plan import (
    add_planner_options,
    add_relative_option,
    add_trajectory_options,
    extrapolated,
    read_trajectory_file,
    trajectory_from_args,
    vehicle_from_args,
)
from quadlab.experiments.results import strict_json


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``certify`` command."""
    p = sub.add_parser(
        "certify",
        help="fly a trajectory across the scenario set (loops, rates, latency, model errors, "
        "gusts, noise): flight-ready or not, and the worst scenario",
    )
    add_planner_options(p)
    add_trajectory_options(p)
    p.add_argument(
        "--trajectory",
        default=None,
        metavar="FILE",
        help="certify this file instead (an exchange CSV or Crazyflie pieces, any of the "
        "variants Crazyswarm and uav_trajectories write); by default across the scenario set "
        "the file records it was certified for, when it records one",
    )
    add_relative_option(p)
    p.add_argument(
        "--scenarios",
        default=None,
        metavar="FILE",
        help="JSON object of scenario ranges (control.scenarios.ScenarioSpec fields); default: "
        "the set a --trajectory file records, else the lab's loops (report direct, and the "
        "firmware's onboard:mellinger and offboard:report when installed); --trackable-by "
        "names the setups of either",
    )
    p.add_argument("--jobs", type=int, default=2, help="worker processes")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_certify)


def _certify(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from quadlab.control.scenarios import ScenarioSpec, certify, parse_setups
    from quadlab.control.vehicle import CRAZYFLIE
    from quadlab.maps import load_world

    if args.jobs < 1:
        from quadlab.experiments.cli import UsageError

        raise UsageError(f"--jobs must be >= 1, got {args.jobs}")
    vehicle, spreads = vehicle_from_args(args)
    recorded = None
    if args.trajectory:
        world = load_world(args.map)
        traj, record = read_trajectory_file(args, world)
        recorded = recorded_spec(record, args.trajectory)
    else:
        world, res = trajectory_from_args(args)
        traj = res.trajectory
    if args.scenarios:
        spec = ScenarioSpec.load(args.scenarios)
    else:
        spec = replace(recorded or ScenarioSpec(), **spreads)  # the calibration's spreads
    named = parse_setups(args.trackable_by) if args.trackable_by is not None else ()
    if named:  # ('none' optimises uncertified and leaves the set as it is)
        spec = replace(spec, setups=named)
    cert = certify(traj, world, spec, args.margin, model=vehicle or CRAZYFLIE, processes=args.jobs)
    doc = {
        **cert.as_dict(),
        "setups": list(spec.setups),
        "set_from": _source(args, recorded, bool(named)),
        "vehicle": args.vehicle,
        "battery": None if vehicle is None else vehicle.battery,
        "spreads_from_vehicle": sorted(spreads) if not args.scenarios else [],
    }
    if vehicle is not None and vehicle.calibrated_speed is not None:
        from quadlab.experiments.pipeline import speed_envelope
        from quadlab.trajopt.limits import dense_times, flatness_profile

        peak = float(flatness_profile(traj, dense_times(traj))["speed"].max())  # the summary's
        doc.update(speed_envelope(peak, vehicle.calibrated_speed))
    if args.json:
        print(strict_json(doc))
    else:
        for r in doc["rows"]:
            print(
                f"{'ok  ' if r['keeps_margin'] else 'FAIL'} {r['status']:9s} "
                f"{r['min_clearance']:6.3f} m  {'in room' if r['inside_room'] else 'LEFT ROOM'}  "
                f"{r['scenario']}" + (f"  ({r['reason']})" if r["reason"] else "")
            )
        w = doc["worst"]
        print(
            f"{world.name}: {'flight-ready' if doc['flight_ready'] else 'NOT flight-ready'} over "
            f"{doc['scenarios']} scenarios of {', '.join(spec.setups)} ({doc['set_from']}) at "
            f"{args.margin:g} m; worst: {w['scenario']} ({w['status']}, "
            f"{w['min_clearance']:.3f} m" + ("" if w["inside_room"] else ", left the room") + ")"
        )
        words = extrapolated(doc)
        if words:
            print(words)
    return 0 if doc["flight_ready"] else 1


def recorded_spec(record: dict | None, source: str):
    """The ScenarioSpec a trajectory file's record says it was certified across, or None."""
    from quadlab.control.scenarios import ScenarioSpec

    cert = (record or {}).get("certificate")
    if not isinstance(cert, dict) or not isinstance(cert.get("scenario_set"), dict):
        return None
    return ScenarioSpec.from_dict(cert["scenario_set"], f"{source}: the recorded scenario set")


def _source(args: argparse.Namespace, recorded, named: bool) -> str:
    """Where the set came from, in words (``named``: --trackable-by named its setups)."""
    if args.scenarios:
        where = args.scenarios
    elif recorded is not None:
        where = "the set the file records"
    else:
        where = "the default set"
    return where + (", setups from --trackable-by" if named else "")
