"""``quadlab export MAP (--kind KIND | --trajectory FILE) [--planner P] --out DIR``: what
the lab flies.

Writes ``trajectory.csv`` (the exchange CSV, 100 Hz), ``crazyflie.csv`` (the high-level
commander pieces, refit into the Crazyflie's memory when longer, re-checked against the
margin and limits), ``flight.png`` and ``export.json`` with the settings, margins, limits,
software versions and the simulated flights in every loop it was flown in (the direct loop,
and with the firmware bindings the lab's onboard and offboard loops), so the lab can tell
later exactly what it flew. Every file records what the trajectory is (``TrajectoryResult
.record``: the certificate of a flight-ready one, its scenario set, margin, vehicle, worst
scenario and quadlab's version; a file exported with --trajectory keeps its own record): the
CSV above its header, the Crazyflie file in ``crazyflie.quadlab.json``, export.json under
``certificate`` and ``record``.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from dataclasses import asdict
from importlib import metadata
from pathlib import Path

from quadlab.experiments.cli.plan import (
    add_planner_options,
    add_relative_option,
    add_trajectory_options,
    read_trajectory_file,
    trackable_names,
    trajectory_from_args,
    vehicle_from_args,
)
from quadlab.experiments.kinds import TRAJECTORIES

PACKAGES = (
    "quadlab",
    "numpy",
    "scipy",
    "osqp",
    "cvxpy",
    "casadi",
    "ompl",
    "python-fcl",
    "cffirmware",
    "cflib",
    "numba",
    "matplotlib",
)


def software_versions() -> dict[str, str]:
    """Installed versions of quadlab and the components it computed with."""
    out = {"python": platform.python_version()}
    for p in PACKAGES:
        try:
            out[p] = metadata.version(p)
        except metadata.PackageNotFoundError:
            out[p] = "not installed"
    return out


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``export`` command."""
    p = sub.add_parser(
        "export", help="export a trajectory for the lab (CSV, Crazyflie, plot, JSON)"
    )
    add_planner_options(p)
    which = p.add_mutually_exclusive_group(required=True)
    which.add_argument("--kind", choices=TRAJECTORIES, help="trajectory kind to plan and export")
    which.add_argument(
        "--trajectory",
        metavar="FILE",
        help="export this trajectory file (exchange CSV or Crazyflie pieces) instead",
    )
    add_relative_option(p)
    add_trajectory_options(p, kind=False)
    p.add_argument("--out", required=True, help="folder to write")
    p.set_defaults(func=_export)


def _export(args: argparse.Namespace) -> int:
    import matplotlib

    matplotlib.use("Agg")
    from quadlab.control import CRAZYFLIE, report_gains
    from quadlab.control.loops import fly
    from quadlab.control.scenarios import lab_loops
    from quadlab.control.tracking import tracking_controllers
    from quadlab.experiments.figures import flight_figure
    from quadlab.experiments.pipeline import loop_limits
    from quadlab.maps import load_world
    from quadlab.maps.version import quadlab_version
    from quadlab.trajopt import ExportRefused
    from quadlab.trajopt.exports import crazyflie_export
    from quadlab.trajopt.limits import check_limits
    from quadlab.trajopt.trajectory_files import write_csv
    from quadlab.trajopt.verify import verify_trajectory

    out = Path(args.out)
    vehicle, _ = vehicle_from_args(args)
    flown_by = vehicle or CRAZYFLIE
    loops = ("report", *lab_loops())
    setups = tracking_controllers(loops)
    if args.trajectory:  # a file made elsewhere: exported and flown as it is
        world = load_world(args.map)
        traj, record = read_trajectory_file(args, world)
        limits = loop_limits(loops, vehicle=vehicle)
        check = verify_trajectory(world, traj, args.margin)
        kind, planner, path, plan_margin = "file", None, traj.evaluate(traj.breaks), None
        summary = {
            **check_limits(traj, limits).as_dict(),
            "kind": kind,
            "duration": traj.duration,
            "segments": traj.num_segments,
            "min_clearance": check.min_clearance,
            "margin": check.margin,
            "keeps_margin": check.ok,
        }
        trackable: tuple[str, ...] = ()
        # the file's own record travels with it (what it was certified for, by whom)
        record = record or {"quadlab": None, "kind": "file", "certificate": None}
        record = {**record, "exported_by": quadlab_version(), "source_file": args.trajectory}
    else:
        optimized = args.kind in ("min-snap-optimized", "min-snap-flight-ready")
        if args.kind == "min-snap-flight-ready" and not trackable_names(args.trackable_by, True):
            from quadlab.experiments.cli import UsageError

            raise UsageError(
                "--kind min-snap-flight-ready needs setups in --trackable-by, not none"
            )
        world, res = trajectory_from_args(args, "min-snap" if optimized else args.kind, optimized)
        traj, limits, check, summary = res.trajectory, res.limits, res.check, res.summary()
        kind, planner, path, plan_margin = (
            args.kind,
            res.plan.method,
            res.plan.path,
            res.plan.margin,
        )
        trackable = trackable_names(args.trackable_by, optimized)
        record = res.record()
    out.mkdir(parents=True, exist_ok=True)
    try:
        fit = crazyflie_export(traj, world, args.margin, limits, out / "crazyflie.csv", record)
        cf = {"file": "crazyflie.csv", **fit.as_dict()}
    except ExportRefused as exc:  # exported without the Crazyflie file, not flown onboard
        cf = {"file": None, "reason": str(exc)}
        setups = {n: c for n, c in setups.items() if c.loop != "onboard"}
    logs = {n: fly(traj, world, c, vehicle=flown_by) for n, c in setups.items()}
    flights = {}
    for n, log in logs.items():
        f = log.summary()
        f["left_bounds"] = not bool(world.contains(log.positions).all())
        f["keeps_margin"] = f["success"] and f["min_clearance"] >= args.margin
        flights[n] = {**f, **setups[n].describe()}
    write_csv(traj, out / "trajectory.csv", record=record)
    fig = flight_figure(world, path, traj, logs["report"], f"{world.name}: {kind} via {planner}")
    fig.savefig(out / "flight.png", dpi=110)
    doc = {
        "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "map": {"source": args.map, "name": world.name, "world": world.to_dict()},
        "settings": {
            "planner": planner,
            "kind": kind,
            "trajectory_file": args.trajectory,
            "speed": args.speed,
            "resolution": args.resolution,
            "seed": args.seed,
            "time_limit": args.time_limit,
            "trackable_by": list(trackable),
            "relative": args.relative,
        },
        "margins": {
            "flown_margin": args.margin,
            "trajectory_margin": check.margin,
            "planning_margin": plan_margin,
            "robot_radius": 0.25,
        },
        "limits": asdict(limits),
        "limit_report": check_limits(traj, limits).as_dict(),
        "trajectory": summary,
        "certificate": record.get("certificate"),
        "record": record,
        "crazyflie": cf,
        "flown_in": list(flights),
        "flights": flights,
        "simulation": {
            **flights["report"],
            "vehicle": asdict(flown_by),
            "vehicle_file": args.vehicle,
            "gains": {k: v.tolist() for k, v in asdict(report_gains()).items()},
        },
        "software": software_versions(),
    }
    (out / "export.json").write_text(
        json.dumps(doc, indent=1, default=float) + "\n", encoding="utf-8"
    )
    ok = all(f["keeps_margin"] and not f["left_bounds"] for f in flights.values())
    print(
        f"wrote {out}/trajectory.csv, {out}/export.json, {out}/flight.png"
        + (
            f", {out}/crazyflie.csv ({cf['pieces']} pieces, {cf['bytes']} of {cf['memory_bytes']} bytes)"
            if cf["file"]
            else f" (no Crazyflie file, so not flown onboard: {cf['reason']})"
        )
        + "; flown in "
        + ", ".join(
            f"{n} ({'keeps' if f['keeps_margin'] and not f['left_bounds'] else 'FAILS'} "
            f"{args.margin:g} m)"
            for n, f in flights.items()
        )
    )
    return 0 if ok else 1
