"""``quadlab plan MAP [--method M] [--resolution R] [--margin M] ... [--json]``."""

from __future__ import annotations

import argparse
import json
import sys

from quadlab.maps import load_world
from quadlab.planners import METHODS, NoPathError, plan


def add_planner_options(p: argparse.ArgumentParser) -> None:
    """Options shared by every command that plans (plan, trajectory, fly, ...)."""
    p.add_argument("map", metavar="MAP", help="bundled map name or JSON path")
    p.add_argument("--method", "--planner", dest="method", default="astar", choices=METHODS)
    p.add_argument("--resolution", type=float, default=0.11, help="grid voxel size, m")
    p.add_argument("--margin", type=float, default=0.25, help="obstacle clearance, m")
    p.add_argument("--time-limit", type=float, default=1.0, help="OMPL planning time, s")
    p.add_argument("--seed", type=int, default=None, help="OMPL random seed")
    p.add_argument("--altitude-weight", type=float, default=0.0, help="low-altitude cost, 1/m")
    p.add_argument("--start", type=float, nargs=3, metavar=("X", "Y", "Z"), default=None)
    p.add_argument("--goal", type=float, nargs=3, metavar=("X", "Y", "Z"), default=None)


def run_planner(args: argparse.Namespace, shortcut: bool):
    """Load the map and plan as the options say (errors propagate to the CLI's handler)."""
    world = load_world(args.map)
    result = plan(
        world,
        args.start,
        args.goal,
        method=args.method,
        resolution=args.resolution,
        margin=args.margin,
        time_limit=args.time_limit,
        seed=args.seed,
        shortcut=shortcut,
        altitude_weight=args.altitude_weight,
    )
    return world, result


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``plan`` command."""
    p = sub.add_parser("plan", help="plan a collision-free path")
    add_planner_options(p)
    p.add_argument("--shortcut", action="store_true", help="prune to line-of-sight waypoints")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_plan)


def _plan(args: argparse.Namespace) -> int:
    try:
        _, r = run_planner(args, args.shortcut)
    except NoPathError as exc:
        print(f"quadlab: no path: {exc}".splitlines()[0], file=sys.stderr)
        return 1
    if args.json:
        print(json.dumps(r.to_dict()))
    else:
        exp = "" if r.expanded is None else f", {r.expanded} nodes expanded"
        print(
            f"{r.method}: {len(r.path)} points, {r.length:.3f} m, min clearance "
            f"{r.min_clearance:.3f} m (margin {r.margin:g}), {r.planning_time * 1e3:.1f} ms{exp}"
        )
    return 0
