"""The time-optimal bound along an optimised trajectory's path: quadlab's exact-ball phase
plane (``trajopt.phase_plane``) against toppra (26-plane outer polytope, seidel solver) in
the same run; median wall times, their ratio, and how far apart the two bounds are.

    python -m quadlab.experiments.benchmarks.bench_bound [MAP ...] [--repeats N]

Needs toppra (the ``test`` or ``bench`` extra).
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from quadlab.experiments.pipeline import AGGRESSIVE_LIMITS, make_trajectory
from quadlab.maps import load_world
from quadlab.trajopt.phase_plane import phase_plane_bound
from quadlab.trajopt.topp import time_optimal_bound

SHARED = Path(__file__).resolve().parents[2].parent / "shared" / "maps"
DEFAULT_MAPS = ("test_maze.json", "maze_2022_1.json", "maze_2022_2.json", "maze_2022_3.json")


def _median_time(fn, repeats: int) -> tuple[float, float]:
    """(median wall time s, value) of ``fn()`` over ``repeats`` calls (after one warm-up)."""
    value = fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), value


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("maps", nargs="*", help="bundled names or JSON paths")
    ap.add_argument("--repeats", type=int, default=9)
    args = ap.parse_args(argv)
    maps = args.maps or [
        str(SHARED / m) if (SHARED / m).exists() else f"lab_maze_{i + 1}"
        for i, m in enumerate(DEFAULT_MAPS[1:])
    ]
    if not args.maps and (SHARED / DEFAULT_MAPS[0]).exists():
        maps.insert(0, str(SHARED / DEFAULT_MAPS[0]))
    f = AGGRESSIVE_LIMITS.thrust_accel
    ratios = []
    for m in maps:
        world = load_world(m)
        traj = make_trajectory(world, "min-snap", optimize_time=True).trajectory
        t_ours, ours = _median_time(lambda traj=traj: phase_plane_bound(traj, f), args.repeats)
        t_topp, theirs = _median_time(lambda traj=traj: time_optimal_bound(traj, f), args.repeats)
        ratios.append(t_topp / t_ours)
        print(
            f"{world.name}: phase plane {t_ours * 1e3:.1f} ms, toppra {t_topp * 1e3:.1f} ms "
            f"({t_topp / t_ours:.2f}x); bounds {ours:.3f} s and {theirs:.3f} s "
            f"(exact ball {100 * (ours / theirs - 1):+.1f} %), trajectory {traj.duration:.2f} s"
        )
    print(f"median speed ratio toppra / phase plane: {statistics.median(ratios):.2f}x")


if __name__ == "__main__":
    main()
