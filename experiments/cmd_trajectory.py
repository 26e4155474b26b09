"""``quadlab trajectory MAP [--planner P] [--kind K] [--speed S] --csv OUT [--crazyflie OUT] [--json]``."""

from __future__ import annotations

import argparse
import json
import sys

from quadlab.experiments.cmd_plan import add_planner_options
from quadlab.experiments.pipeline import KINDS, make_trajectory
from quadlab.maps import load_world
from quadlab.planners import NoPathError
from quadlab.trajopt.exports import write_crazyflie, write_csv


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``trajectory`` command."""
    p = sub.add_parser("trajectory", help="plan and generate a trajectory, export it")
    add_planner_options(p)
    p.add_argument("--kind", default="constant-velocity", choices=KINDS)
    p.add_argument("--speed", type=float, default=1.0, help="m/s")
    p.add_argument(
        "--optimize-time",
        action="store_true",
        help="min-snap: collision-safe, time-optimised, scaled to the Crazyflie's limits",
    )
    p.add_argument("--csv", required=True, help="exchange CSV to write (100 Hz)")
    p.add_argument("--crazyflie", default=None, help="Crazyflie piece file to write")
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    p.set_defaults(func=_trajectory)


def _trajectory(args: argparse.Namespace) -> int:
    world = load_world(args.map)
    try:
        res = make_trajectory(
            world,
            args.kind,
            method=args.method,
            speed=args.speed,
            margin=args.margin,
            resolution=args.resolution,
            time_limit=args.time_limit,
            seed=args.seed,
            altitude_weight=args.altitude_weight,
            start=args.start,
            goal=args.goal,
            optimize_time=args.optimize_time,
        )
    except NoPathError as exc:
        print(f"quadlab: no path: {exc}".splitlines()[0], file=sys.stderr)
        return 1
    if args.crazyflie:
        write_crazyflie(res.trajectory, args.crazyflie)  # refused before any file is written
    write_csv(res.trajectory, args.csv)
    s = res.summary()
    if args.json:
        print(json.dumps(s))
    else:
        ok = "keeps" if s["keeps_margin"] else "does NOT keep"
        print(
            f"{s['kind']} via {s['planner']}: {s['duration']:.2f} s, {s['segments']} segments, "
            f"peak {s['peak_speed']:.2f} m/s, min clearance {s['min_clearance']:.3f} m ({ok} the "
            f"{s['margin']:g} m margin) -> {args.csv}"
        )
    return 0
