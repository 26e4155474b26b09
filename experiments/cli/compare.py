"""``quadlab compare [MAP...] --out DIR [--jobs N] [--preset report]``: the main job."""

from __future__ import annotations

import argparse
import sys

from quadlab.experiments.cli.plan import add_vehicle_options, vehicle_from_args
from quadlab.experiments.kinds import DEFAULT_TRAJECTORIES, PLANNERS, TRAJECTORIES


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``compare`` command."""
    p = sub.add_parser("compare", help="every map x planner x trajectory: plan, fly, compare")
    p.add_argument(
        "maps", nargs="*", metavar="MAP", help="bundled names or JSON paths (default: all bundled)"
    )
    p.add_argument("--out", required=True, help="results folder (resumes if it holds results)")
    p.add_argument("--jobs", type=int, default=2, help="worker processes")
    p.add_argument("--planners", nargs="+", default=list(PLANNERS))
    p.add_argument(
        "--kinds",
        "--trajectories",
        dest="trajectories",
        nargs="+",
        default=list(DEFAULT_TRAJECTORIES),
        help=f"trajectory kinds ({', '.join(TRAJECTORIES)}; default "
        f"{', '.join(DEFAULT_TRAJECTORIES)})",
    )
    p.add_argument("--margin", type=float, default=0.25, help="flown clearance required, m")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-topp", action="store_true", help="skip the time-optimal bound")
    p.add_argument("--no-progress", action="store_true")
    add_vehicle_options(p)
    p.add_argument(
        "--preset",
        choices=["report"],
        default=None,
        help="report: the lab maze legs, A*, constant velocity vs optimised min snap, "
        "plus the report's margin advice and hurdle experiment",
    )
    p.set_defaults(func=_compare)


def _compare(args: argparse.Namespace) -> int:
    from quadlab.experiments.compare import (
        bar_chart,
        combinations,
        format_table,
        run_compare,
        summary_line,
    )
    from quadlab.maps import bundled_names
    from tqdm import tqdm

    if args.jobs < 1:
        from quadlab.experiments.cli import UsageError

        raise UsageError(f"--jobs must be >= 1, got {args.jobs}")
    vehicle, spreads = vehicle_from_args(args)
    if args.preset == "report":
        from quadlab.experiments.scripts.report_maze import LEGS

        args.maps, args.planners = list(LEGS), ["astar"]
        args.trajectories = ["constant-velocity", "min-snap-flight-ready"]
    maps = args.maps or bundled_names()
    total = len(combinations(maps, args.planners, args.trajectories))  # bad names stop here
    bar = tqdm(
        total=total,
        disable=args.no_progress,
        unit="flight",
        file=sys.stderr,
    )

    def tick(row: dict) -> None:
        bar.update(1)
        bar.set_postfix_str(
            f"{row['map'][-18:]} {row['planner']} {row['trajectory']}: {'ok' if row['success'] else 'FAIL'}"
        )

    rows = run_compare(
        args.out,
        maps,
        args.planners,
        args.trajectories,
        jobs=args.jobs,
        progress=tick,
        margin=args.margin,
        seed=args.seed,
        topp=not args.no_topp,
        vehicle=vehicle,
        spreads=tuple(sorted(spreads.items())),
    )
    bar.close()
    bar_chart(rows, f"{args.out}/flight_times.png")
    _step_figure(args.out)
    print(format_table(rows))
    if args.preset == "report":
        from quadlab.experiments.scripts.report_maze import run

        doc = run(args.out)
        for r in doc["hurdle"]:
            print(
                f"hurdle, {r['case']} ({r['speed']} m/s, margin {r['margin']} m): through the hurdle "
                f"{r['through_hurdle']}, {r['status']}, flown clearance {r['min_clearance']:.3f} m"
            )
    print(f"{summary_line(rows)}; results in {args.out}/results.json")
    return 0


def _step_figure(out: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from quadlab.control.step_response import plot_step_response, step_response

    m, log = step_response("z", 0.5)
    fig, _ = plot_step_response(log, m)
    fig.tight_layout()
    fig.savefig(f"{out}/step_response_z.png", dpi=100)
    plt.close(fig)
