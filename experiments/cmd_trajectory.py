"""``quadlab trajectory MAP [--planner P] [--kind K] [--speed S] --csv OUT [--crazyflie OUT] [--json]``."""

from __future__ import annotations

import argparse

from quadlab.experiments.cmd_plan import (
    add_planner_options,
    add_trajectory_options,
    trajectory_from_args,
)
from quadlab.experiments.results import strict_json
from quadlab.trajopt.exports import write_crazyflie, write_csv


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``trajectory`` command."""
    p = sub.add_parser("trajectory", help="plan and generate a trajectory, export it")
    add_planner_options(p)
    add_trajectory_options(p)
    p.add_argument("--csv", required=True, help="exchange CSV to write (100 Hz)")
    p.add_argument("--crazyflie", default=None, help="Crazyflie piece file to write")
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    p.set_defaults(func=_trajectory)


def _trajectory(args: argparse.Namespace) -> int:
    _, res = trajectory_from_args(args)
    if args.crazyflie:
        write_crazyflie(res.trajectory, args.crazyflie)  # refused before any file is written
    write_csv(res.trajectory, args.csv)
    s = res.summary()
    if args.json:
        print(strict_json(s))
    else:
        ok = "keeps" if s["keeps_margin"] else "does NOT keep"
        print(
            f"{s['kind']} via {s['planner']}: {s['duration']:.2f} s, {s['segments']} segments, "
            f"peak {s['peak_speed']:.2f} m/s, min clearance {s['min_clearance']:.3f} m ({ok} the "
            f"{s['margin']:g} m margin)"
            + "".join(
                f"; {n} flies it in {f['flight_time']:.2f} s keeping {f['min_clearance']:.3f} m"
                for n, f in s.get("tracking_flights", {}).items()
            )
            + (f", {s['flight_over_bound']:.2f}x the bound" if "flight_over_bound" in s else "")
            + f" -> {args.csv}"
        )
    return 0
