"""Simulator speed: a 20 s flight in quadlab and in RotorPy at the same step size, and a
batch of 100 disturbed flights.

Both fly the same minimum-snap trajectory (20 s, seeded waypoints) with a geometric
controller at sim rates of 100 and 400 Hz (quadlab: physics = control rate, RK4; RotorPy:
its Environment with solve_ivp per step). Prints medians and the speed ratio.

    python -m quadlab.experiments.benchmarks.bench_sim [--repeats N] [--batch 100]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np
from quadlab.control import Disturbances, simulate, simulate_batch
from quadlab.trajopt import min_snap


def flight_20s() -> object:
    rng = np.random.default_rng(0)
    w = np.vstack([[0, 0, 1], rng.uniform([-2, -2, 0.5], [2, 2, 2], (8, 3))])
    tr = min_snap(w, speed=1.0)
    return min_snap(w, tr.durations * 20.0 / tr.duration)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--rotorpy-repeats", type=int, default=1)
    ap.add_argument("--batch", type=int, default=100)
    ap.add_argument("--rates", type=float, nargs="+", default=[100.0, 400.0])
    args = ap.parse_args(argv)
    tr = flight_20s()
    print(f"trajectory: {tr.duration:.1f} s, {tr.num_segments} segments")
    simulate(tr, t_final=1.0)  # compile / load the kernels outside the timings
    for rate in args.rates:
        ours = []
        for _ in range(args.repeats):
            t = time.perf_counter()
            log = simulate(tr, physics_rate=rate, control_rate=rate, t_final=20.0)
            ours.append(time.perf_counter() - t)
        line = f"{rate:5.0f} Hz  quadlab {statistics.median(ours) * 1e3:8.1f} ms ({20.0 / statistics.median(ours):7.0f}x real time)"
        try:
            from quadlab.control.rotorpy_adapter import fly_in_rotorpy

            theirs = []
            for _ in range(args.rotorpy_repeats):
                t = time.perf_counter()
                res = fly_in_rotorpy(tr, None, sim_rate=rate, t_final=20.0)
                theirs.append(time.perf_counter() - t)
            rp = statistics.median(theirs)
            dev = np.abs(
                res["state"]["x"][: len(log.positions)] - log.positions[: len(res["state"]["x"])]
            ).max()
            line += (
                f"   RotorPy {rp * 1e3:9.1f} ms ({20.0 / rp:5.1f}x real time)   quadlab is {rp / statistics.median(ours):6.0f}x"
                f" faster   (paths differ by {dev:.3f} m: RotorPy's own SE3Control gains)"
            )
        except ImportError:
            line += "   RotorPy not installed"
        print(line)
    jobs = [
        {
            "trajectory": tr,
            "t_final": 20.0,
            "disturbances": Disturbances(gust_std=0.3, position_noise=0.002, seed=i),
        }
        for i in range(args.batch)
    ]
    for procs in sorted({1, os.cpu_count() or 1}):
        t = time.perf_counter()
        logs = simulate_batch(jobs, processes=procs)
        dt = time.perf_counter() - t
        ok = sum(lg.status in ("completed", "timed_out") for lg in logs)
        print(
            f"batch of {args.batch} 20 s flights at 500 Hz, {procs} process(es): {dt:.2f} s ({ok} finished without divergence)"
        )


if __name__ == "__main__":
    main()
