"""``quadlab trajectory MAP [--planner P] [--kind K] [--speed S] --csv OUT [--crazyflie OUT] [--json]``."""

from __future__ import annotations

import argparse

from quadlab.experiments.cli.plan import (
    add_planner_options,
    add_trajectory_options,
    extrapolated,
    trajectory_from_args,
)
from quadlab.experiments.results import strict_json


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``trajectory`` command."""
    p = sub.add_parser(
        "trajectory",
        help="plan a path and generate a trajectory; write it as an exchange CSV and Crazyflie pieces",
    )
    add_planner_options(p)
    add_trajectory_options(p)
    p.add_argument(
        "--csv",
        required=True,
        help="exchange CSV to write (100 Hz; a '# quadlab:' line above the header records the "
        "kind, margin and, for a flight-ready trajectory, its certificate: the scenario set, "
        "vehicle, worst scenario and version)",
    )
    p.add_argument(
        "--limit",
        action="store_true",
        help="with a flight-ready trajectory: also solve the point-mass limit through its "
        "corridor (rest to rest at the same thrust; an IPOPT solve of 0.1-2 s) and report "
        "the duration over it",
    )
    p.add_argument(
        "--crazyflie",
        default=None,
        help="Crazyflie piece file to write, its record in NAME.quadlab.json beside it (refit "
        "into at most 31 pieces within 1 cm when "
        "longer; the pieces re-checked against the margin and limits)",
    )
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    p.set_defaults(func=_trajectory)


def _trajectory(args: argparse.Namespace) -> int:
    from quadlab.trajopt.exports import crazyflie_export
    from quadlab.trajopt.trajectory_files import write_csv

    world, res = trajectory_from_args(args)
    cf = None
    record = res.record()
    if args.crazyflie:  # refused (ExportRefused: exit 1) before any file is written
        cf = crazyflie_export(
            res.trajectory, world, args.margin, res.limits, args.crazyflie, record
        )
    write_csv(res.trajectory, args.csv, record=record)
    s = res.summary()
    if cf is not None:
        s["crazyflie"] = {"file": args.crazyflie, **cf.as_dict()}
    if args.json:
        print(strict_json(s))
    else:
        ok = "keeps" if s["keeps_margin"] else "does NOT keep"
        print(
            f"{s['kind']} via {s['planner']}: {s['duration']:.2f} s, {s['segments']} segments, "
            f"peak {s['peak_speed']:.2f} m/s, min clearance {s['min_clearance']:.3f} m ({ok} the "
            f"{s['margin']:g} m margin)"
            + (
                f"; flight-ready over {s['scenarios']} scenarios of "
                f"{', '.join(s['scenario_setups'])} in {s['rounds']} round(s), worst "
                f"{s['worst_scenario']} at {s['worst_clearance']:.3f} m, the nominal flight "
                f"at the goal in {s['nominal_flight_time']:.2f} s; "
                + (
                    f"{s['duration_over_point_mass']:.2f}x the point-mass limit "
                    f"{s['point_mass_limit']:.2f} s through its corridor"
                    if s.get("point_mass_limit") is not None
                    else "no point-mass limit (" + s["point_mass_error"] + ")"
                    if "point_mass_error" in s
                    else f"{s['iterations']} optimiser iterations"
                )
                if s.get("flight_ready")
                else ""
            )
            + (
                f", {s['duration_over_bound']:.2f}x its path's bound"
                if "duration_over_bound" in s
                else ""
            )
            + (f"; {words}" if (words := extrapolated(s)) else "")
            + f" -> {args.csv}"
            + ("" if s["keeps_margin"] else " (written to look at; not safe to fly: exit 1)")
            + (
                f", {args.crazyflie} ({cf.pieces} pieces, {cf.bytes} of "
                f"{cf.as_dict()['memory_bytes']} bytes"
                + (f", refit within {cf.max_error * 1e3:.3f} mm)" if cf.refit else ")")
                if cf is not None
                else ""
            )
        )
    # a trajectory that does not keep the margin is a request without a safe answer
    return 0 if s["keeps_margin"] else 1
