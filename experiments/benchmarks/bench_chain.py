"""The whole chain for one lab-maze leg: plan, optimised minimum snap (with its margin
checks), verification, simulation; median wall time and each stage's share.

    python -m quadlab.experiments.benchmarks.bench_chain [--map MAP] [--repeats N]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from quadlab.control import simulate
from quadlab.experiments.pipeline import AGGRESSIVE_LIMITS, optimized_margins
from quadlab.maps import load_world
from quadlab.planners import plan
from quadlab.trajopt.safe import safe_min_snap
from quadlab.trajopt.verify import verify_trajectory

SHARED = Path(__file__).resolve().parents[2].parent / "shared" / "maps" / "maze_2022_1.json"


def chain(world) -> dict[str, float]:
    """Stage times (s) of one run."""
    t = {}
    t0 = time.perf_counter()
    traj_margin, plan_margin = optimized_margins(world, 0.25)
    p = plan(world, margin=plan_margin, shortcut=True)
    t["plan (A* + shortcut)"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    safe = safe_min_snap(world, p.path, traj_margin, AGGRESSIVE_LIMITS)
    t["min snap (insert, optimise times, scale)"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    ok = verify_trajectory(world, safe.trajectory, traj_margin).ok
    t["verification (fcl, 1 cm rule)"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    log = simulate(safe.trajectory, world)
    t["simulation (500 Hz)"] = time.perf_counter() - t0
    assert ok and log.status == "completed"
    return t


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--map", default=str(SHARED) if SHARED.exists() else "lab_maze_1")
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args(argv)
    world = load_world(args.map)
    chain(world)  # load the compiled kernels first
    runs = [chain(world) for _ in range(args.repeats)]
    totals = [sum(r.values()) for r in runs]
    med = statistics.median(totals)
    print(
        f"{world.name}: whole chain median {med * 1e3:.0f} ms over {args.repeats} runs (target < 1000 ms)"
    )
    for stage in runs[0]:
        s = statistics.median(r[stage] for r in runs)
        print(f"  {stage:42s} {s * 1e3:8.1f} ms  {100 * s / med:5.1f} %")


if __name__ == "__main__":
    main()
