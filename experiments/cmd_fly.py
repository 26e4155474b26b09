"""``quadlab fly MAP [planner and trajectory options] [--json] [--plot OUT.png]``."""

from __future__ import annotations

import argparse

from quadlab.control import simulate
from quadlab.experiments.cmd_plan import (
    add_planner_options,
    add_trajectory_options,
    trajectory_from_args,
)
from quadlab.experiments.results import strict_json


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``fly`` command."""
    p = sub.add_parser("fly", help="plan, generate and fly a trajectory in simulation")
    add_planner_options(p)
    add_trajectory_options(p)
    p.add_argument("--robot-radius", type=float, default=0.25, help="collision radius, m")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", default=None, help="PNG of the planned, commanded and flown paths")
    p.set_defaults(func=_fly)


def _fly(args: argparse.Namespace) -> int:
    world, res = trajectory_from_args(args)
    log = simulate(res.trajectory, world, robot_radius=args.robot_radius)
    out = {
        **log.summary(),
        "planning_time": res.plan.planning_time,
        "trajectory_time": res.generation_time,
        "trajectory_keeps_margin": res.check.ok,
        "kind": res.kind,
        "planner": res.plan.method,
    }
    bound = res.summary().get("time_optimal_bound")  # the smooth kinds only
    if bound is not None:
        out.update(time_optimal_bound=bound, flight_over_bound=log.flight_time / bound)
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        from quadlab.experiments.figures import flight_figure

        flight_figure(
            world,
            res.plan.path,
            res.trajectory,
            log,
            f"{world.name}: {res.kind} via {res.plan.method}",
        ).savefig(args.plot, dpi=110)
    if args.json:
        print(strict_json(out))
    else:
        print(
            f"{world.name} {res.kind} via {res.plan.method}: {log.status}, flight time {log.flight_time:.2f} s, "
            f"min clearance {log.min_clearance:.3f} m, max tracking error {out['max_tracking_error']:.3f} m"
            + (f", {out['flight_over_bound']:.2f}x the time-optimal bound" if bound else "")
        )
    return 0 if out["success"] else 1
