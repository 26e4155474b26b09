"""Flight-ready trajectories (``experiments.flight_ready``): optimisation and certification
wall times apart, against today's ``--optimize-time`` trajectory (``trajopt.safe``'s
insertion and scaling, uncertified) in the same run; medians over repeats, the flight time
and the worst scenario's clearance.

    python -m quadlab.experiments.benchmarks.bench_flight_ready [MAP ...] [--repeats N]
        [--setups report,rotorpy,...]

The default scenario set is the report controller's (compiled loop); name firmware loops
in ``--setups`` to add their cost (reported in the same columns).
"""

from __future__ import annotations

import argparse
import statistics
import time

from quadlab.control.scenarios import ScenarioSpec, parse_setups
from quadlab.experiments.flight_ready import NotFlightReadyError, flight_ready_trajectory
from quadlab.experiments.pipeline import make_trajectory
from quadlab.maps import load_world

DEFAULT_MAPS = ("lab_maze_1", "lab_maze_2", "lab_maze_3", "window_wall")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("maps", nargs="*", help="bundled names or JSON paths")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--setups", default="report")
    args = ap.parse_args(argv)
    spec = ScenarioSpec(setups=parse_setups(args.setups))
    for m in args.maps or DEFAULT_MAPS:
        world = load_world(m)
        opt, cert, peer = [], [], []
        try:
            for _ in range(args.repeats):
                r = flight_ready_trajectory(world, 0.25, spec=spec)
                opt.append(r.optimisation_time)
                cert.append(r.certification_time)
                t0 = time.perf_counter()
                make_trajectory(world, "min-snap", optimize_time=True)
                peer.append(time.perf_counter() - t0)
        except NotFlightReadyError as exc:
            print(f"{world.name}: {exc}")
            continue
        o, c, p = (statistics.median(x) for x in (opt, cert, peer))
        print(
            f"{world.name}: optimisation {o:.2f} s ({o / p:.2f}x the insertion trajectory's "
            f"{p:.2f} s), certification {c:.2f} s over {len(r.certificate.results)} scenarios "
            f"in {len(r.rounds)} round(s); flight-ready {r.solution.trajectory.duration:.2f} s, "
            f"worst clearance {r.certificate.worst.min_clearance:.3f} m"
        )


if __name__ == "__main__":
    main()
