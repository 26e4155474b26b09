"""``quadlab export MAP --trajectory KIND [--planner P] --out DIR``: what the lab flies.

Writes ``trajectory.csv`` (the exchange CSV, 100 Hz), ``crazyflie.csv`` (the high-level
commander pieces, when they fit the Crazyflie's memory), ``flight.png`` and ``export.json``
with the settings, margins, limits, software versions and the simulated result, so the
lab can tell later exactly what it flew.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from dataclasses import asdict
from importlib import metadata
from pathlib import Path

from quadlab.experiments.cmd_plan import (
    add_planner_options,
    add_trajectory_options,
    trackable_names,
    trajectory_from_args,
)
from quadlab.experiments.combos import TRAJECTORIES

PACKAGES = (
    "quadlab",
    "numpy",
    "scipy",
    "osqp",
    "cvxpy",
    "casadi",
    "ompl",
    "python-fcl",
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
    p.add_argument("--trajectory", required=True, choices=TRAJECTORIES)
    add_trajectory_options(p, kind=False)
    p.add_argument("--out", required=True, help="folder to write")
    p.set_defaults(func=_export)


def _export(args: argparse.Namespace) -> int:
    import matplotlib

    matplotlib.use("Agg")
    from quadlab.control import CRAZYFLIE, report_gains, simulate
    from quadlab.experiments.figures import flight_figure
    from quadlab.experiments.pipeline import AGGRESSIVE_LIMITS
    from quadlab.trajopt import ExportError
    from quadlab.trajopt.exports import CRAZYFLIE_MAX_PIECES, write_crazyflie, write_csv
    from quadlab.trajopt.limits import check_limits

    out = Path(args.out)
    optimized = args.trajectory == "min-snap-optimized"
    world, res = trajectory_from_args(args, "min-snap" if optimized else args.trajectory, optimized)
    out.mkdir(parents=True, exist_ok=True)
    log = simulate(res.trajectory, world)
    write_csv(res.trajectory, out / "trajectory.csv")
    try:
        write_crazyflie(res.trajectory, out / "crazyflie.csv")
        cf = {"file": "crazyflie.csv", "pieces": res.trajectory.num_segments}
    except ExportError as exc:
        cf = {"file": None, "reason": str(exc), "max_pieces": CRAZYFLIE_MAX_PIECES}
    fig = flight_figure(
        world,
        res.plan.path,
        res.trajectory,
        log,
        f"{world.name}: {args.trajectory} via {res.plan.method}",
    )
    fig.savefig(out / "flight.png", dpi=110)
    doc = {
        "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "map": {"source": args.map, "name": world.name, "world": world.to_dict()},
        "settings": {
            "planner": res.plan.method,
            "trajectory": args.trajectory,
            "speed": args.speed,
            "resolution": args.resolution,
            "seed": args.seed,
            "time_limit": args.time_limit,
            "trackable_by": list(trackable_names(args.trackable_by, optimized)),
            "bound_ratio": args.bound_ratio,
        },
        "margins": {
            "flown_margin": args.margin,
            "trajectory_margin": res.check.margin,
            "planning_margin": res.plan.margin,
            "robot_radius": 0.25,
        },
        "limits": asdict(AGGRESSIVE_LIMITS),
        "limit_report": check_limits(res.trajectory, AGGRESSIVE_LIMITS).as_dict(),
        "trajectory": res.summary(),
        "crazyflie": cf,
        "simulation": {
            **log.summary(),
            "vehicle": asdict(CRAZYFLIE),
            "gains": {k: v.tolist() for k, v in asdict(report_gains()).items()},
        },
        "software": software_versions(),
    }
    (out / "export.json").write_text(
        json.dumps(doc, indent=1, default=float) + "\n", encoding="utf-8"
    )
    print(
        f"wrote {out}/trajectory.csv, {out}/export.json, {out}/flight.png"
        + (", crazyflie.csv" if cf["file"] else f" (no Crazyflie file: {cf['reason']})")
    )
    return 0 if log.summary()["success"] else 1
