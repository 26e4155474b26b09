"""``quadlab certify MAP [planner and trajectory options | --trajectory FILE] [--scenarios
FILE] [--json]``: fly a trajectory across the scenario set (``control.scenarios``) and say
whether it is flight-ready (exit 0) or not (exit 1), with the worst scenario."""

from __future__ import annotations

import argparse

from quadlab.experiments.cli.plan import (
    add_planner_options,
    add_trajectory_options,
    trajectory_from_args,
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
    p.add_argument("--trajectory", default=None, metavar="FILE", help="certify this file instead")
    p.add_argument(
        "--scenarios",
        default=None,
        metavar="FILE",
        help="JSON object of scenario ranges (control.scenarios.ScenarioSpec fields); default: "
        "the lab's loops (report direct, and the firmware's onboard:mellinger and "
        "offboard:report when installed)",
    )
    p.add_argument("--jobs", type=int, default=2, help="worker processes")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_certify)


def _certify(args: argparse.Namespace) -> int:
    from quadlab.control.scenarios import ScenarioSpec, certify
    from quadlab.maps import load_world
    from quadlab.trajopt.exports import read_trajectory

    if args.jobs < 1:
        from quadlab.experiments.cli import UsageError

        raise UsageError(f"--jobs must be >= 1, got {args.jobs}")
    spec = ScenarioSpec.load(args.scenarios) if args.scenarios else ScenarioSpec()
    if args.trajectory:
        world, traj = load_world(args.map), read_trajectory(args.trajectory)
    else:
        world, res = trajectory_from_args(args)
        traj = res.trajectory
    cert = certify(traj, world, spec, args.margin, processes=args.jobs)
    doc = cert.as_dict()
    if args.json:
        print(strict_json(doc))
    else:
        for r in doc["rows"]:
            print(
                f"{'ok  ' if r['keeps_margin'] else 'FAIL'} {r['status']:9s} "
                f"{r['min_clearance']:6.3f} m  {'in room' if r['inside_room'] else 'LEFT ROOM'}  "
                f"{r['scenario']}"
            )
        w = doc["worst"]
        print(
            f"{world.name}: {'flight-ready' if doc['flight_ready'] else 'NOT flight-ready'} over "
            f"{doc['scenarios']} scenarios at {args.margin:g} m; worst: {w['scenario']} "
            f"({w['status']}, {w['min_clearance']:.3f} m"
            + ("" if w["inside_room"] else ", left the room")
            + ")"
        )
    return 0 if doc["flight_ready"] else 1
