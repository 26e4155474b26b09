"""Flight-ready trajectories (``experiments.flight_ready``), the corridor solve's two methods
side by side in the same run (scipy's L-BFGS-B, the default, and the compiled L-BFGS,
``trajopt.spatiotemporal.lbfgs_backend``), against issue 26's targets: the optimiser's
iterations over every round, the optimisation and certification wall times, flight-ready
in all, the trajectory's duration and its nominal flight's time at the goal. Medians over
repeats; the compiled kernels are loaded before the first timing.

    python -m quadlab.experiments.benchmarks.bench_flight_ready [MAP ...] [--repeats N]
        [--setups report,onboard:mellinger,...]

The default scenario set is the report controller's (compiled loop); name firmware loops
in ``--setups`` to add their cost. Targets (this 2-core machine): <= 500 iterations;
optimisation <= 50 ms on a lab leg, <= 100 ms on test_maze; flight-ready over the compiled
loop's scenarios <= 0.3 s on a lab leg, <= 0.6 s on test_maze.
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

from quadlab.control.scenarios import ScenarioSpec, parse_setups
from quadlab.experiments.flight_ready import NotFlightReadyError, flight_ready_trajectory
from quadlab.maps import load_world
from quadlab.trajopt.spatiotemporal.lbfgs_backend import METHODS

SHARED_MAPS = Path(__file__).resolve().parents[2].parent / "shared" / "maps"
DEFAULT_MAPS = ("lab_maze_1", "lab_maze_2", "lab_maze_3")
SHARED = ("test_maze", "maze_2022_1", "maze_2022_2", "maze_2022_3")


def _maps(names: list[str]) -> list[str]:
    if names:
        return names
    shared = [
        str(SHARED_MAPS / f"{n}.json") for n in SHARED if (SHARED_MAPS / f"{n}.json").is_file()
    ]
    return [*shared, *DEFAULT_MAPS]


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("maps", nargs="*", help="bundled names or JSON paths")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--setups", default="report")
    args = ap.parse_args(argv)
    spec = ScenarioSpec(setups=parse_setups(args.setups))
    warm = load_world("lab_maze_1")
    for method in METHODS:  # kernels loaded outside the timings
        flight_ready_trajectory(warm, 0.25, spec=spec, optimiser=method)
    print(
        f"{'map':14s} {'method':9s} {'iter':>6s} {'optim s':>8s} {'cert s':>7s} "
        f"{'ready s':>8s} {'traj s':>7s} {'flight s':>8s} {'rounds':>6s}"
    )
    for m in _maps(args.maps):
        world = load_world(m)
        for method in METHODS:
            runs = []
            try:
                for _ in range(args.repeats):
                    runs.append(flight_ready_trajectory(world, 0.25, spec=spec, optimiser=method))
            except NotFlightReadyError as exc:
                print(f"{world.name:14s} {method:9s} not flight-ready: {exc}".splitlines()[0])
                continue
            r = runs[-1]
            opt = statistics.median(x.optimisation_time for x in runs)
            cert = statistics.median(x.certification_time for x in runs)
            ready = statistics.median(sum(x.timings().values()) for x in runs)
            print(
                f"{world.name:14s} {method:9s} {r.iterations:6d} {opt:8.3f} {cert:7.3f} "
                f"{ready:8.3f} {r.solution.trajectory.duration:7.3f} "
                f"{r.certificate.results[0].flight_time:8.2f} {len(r.rounds):6d}"
            )


if __name__ == "__main__":
    main()
