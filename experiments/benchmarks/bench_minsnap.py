"""Minimum snap: quadlab's backends against real peers, N = 5 ... 10,000 segments.

Random waypoints (seeded, 1-2 m apart), times at 1 m/s, rest to rest. Peers, each run in the
same process and only up to the size where it takes under ~20 s in all:
* spline-trajectory ``SepticSpline3D`` (C++ MINCO);
* minsnap-trajectories (closed form of Bry & Roy);
* RotorPy ``MinSnap`` (v_avg = 1 m/s gives the same segment times).
Costs are checked to agree (relative 1e-6) with quadlab's closed form where computable.

    python -m quadlab.experiments.benchmarks.bench_minsnap [--sizes 5 10 ...] [--budget S]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from quadlab.trajopt.qp import MinDerivativeProblem, solve
from quadlab.trajopt.qp._closed_form_kernel import closed_form

SIZES = (5, 10, 20, 50, 100, 1000, 10000)


def waypoints(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(n + 1, 3) random waypoints 1-2 m apart and (n,) times at 1 m/s."""
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(n, 3))
    d *= rng.uniform(1.0, 2.0, (n, 1)) / np.linalg.norm(d, axis=1, keepdims=True)
    w = np.vstack([np.zeros(3), np.cumsum(d, axis=0)])
    return w, np.linalg.norm(d, axis=1)


def timed(fn, budget: float, max_repeats: int = 200) -> tuple[float, object]:
    """Median wall time (s) of fn() over repeats that fit the budget, and its last result."""
    times, out = [], None
    start = time.perf_counter()
    while len(times) < max_repeats and (len(times) < 3 or time.perf_counter() - start < budget):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
        if times[-1] > budget:
            break
    return statistics.median(times), out


def snap_cost_from_coeffs(coeffs: np.ndarray, durations: np.ndarray) -> float:
    """Exact integral of squared snap of (M, 8, 3) ascending-power coefficients."""
    total = 0.0
    for c, T in zip(coeffs, durations, strict=True):
        for a in range(c.shape[1]):
            s = np.polynomial.polynomial.polyder(c[:, a], 4)
            sq = np.polynomial.polynomial.polymul(s, s)
            total += np.polynomial.polynomial.polyval(T, np.polynomial.polynomial.polyint(sq))
    return float(total)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    ap.add_argument(
        "--budget", type=float, default=2.0, help="seconds of repeats per method and size"
    )
    args = ap.parse_args(argv)
    z = np.zeros((3, 3))
    w, t = waypoints(5)
    closed_form(t, w, z, z, 4)  # compile / load outside the timings
    try:
        import spline_trajectory as stj
    except ImportError:
        stj = None
    try:
        import minsnap_trajectories as mst
    except ImportError:
        mst = None
    try:
        from rotorpy.trajectories.minsnap import MinSnap
    except ImportError:
        MinSnap = None
    peer_cap = {
        "minsnap-trajectories": 200,
        "RotorPy MinSnap": 100,
        "quadlab osqp": 1000,
        "quadlab cvxpy": 100,
    }
    header = (
        f"{'N':>6s} {'method':34s} {'median ms':>11s} {'x spline-traj':>13s} {'cost rel. err':>14s}"
    )
    print(header)
    print("-" * len(header))
    for n in args.sizes:
        w, t = waypoints(n)
        rows = {}
        ref = solve(MinDerivativeProblem(w, t, 4))
        ref_cost = ref.cost
        rows["quadlab closed form (API)"] = timed(
            lambda: solve(MinDerivativeProblem(w, t, 4)), args.budget
        )
        rows["quadlab closed form (kernel)"] = timed(
            lambda: closed_form(t, w, z, z, 4), args.budget
        )
        if n <= peer_cap["quadlab osqp"]:
            rows["quadlab osqp"] = timed(
                lambda: solve(MinDerivativeProblem(w, t, 4), "osqp"), args.budget
            )
        if n <= peer_cap["quadlab cvxpy"]:
            rows["quadlab cvxpy"] = timed(
                lambda: solve(MinDerivativeProblem(w, t, 4), "cvxpy"), args.budget
            )
        if stj is not None:
            times = np.concatenate([[0.0], np.cumsum(t)])
            bc = stj.BoundaryConditions3D()
            rows["spline-trajectory SepticSpline3D"] = timed(
                lambda: stj.SepticSpline3D(times, w, bc), args.budget
            )
        if mst is not None and n <= peer_cap["minsnap-trajectories"]:
            zero = np.zeros(3)
            refs = [mst.Waypoint(0.0, w[0], velocity=zero, acceleration=zero, jerk=zero)]
            refs += [
                mst.Waypoint(float(x), p) for x, p in zip(np.cumsum(t)[:-1], w[1:-1], strict=True)
            ]
            refs.append(
                mst.Waypoint(float(np.sum(t)), w[-1], velocity=zero, acceleration=zero, jerk=zero)
            )
            rows["minsnap-trajectories"] = timed(
                lambda: mst.generate_trajectory(
                    refs, degree=7, idx_minimized_orders=4, num_continuous_orders=4
                ),
                args.budget,
            )
        if MinSnap is not None and n <= peer_cap["RotorPy MinSnap"]:
            rows["RotorPy MinSnap"] = timed(
                lambda: MinSnap(w, v_avg=1.0, verbose=False), args.budget
            )
        base = rows.get("spline-trajectory SepticSpline3D", (None,))[0]
        for name, (sec, out) in rows.items():
            cost = None
            if name.startswith("quadlab closed form (kernel)"):
                cost = out[2]
            elif name.startswith("quadlab"):
                cost = out.cost
            elif name.startswith("spline"):
                cost = out.energy
            elif name == "minsnap-trajectories":
                cost = snap_cost_from_coeffs(out.coefficients, out.durations)
            elif name == "RotorPy MinSnap":
                c = np.asarray(out.x_poly)  # (M, 3, 8) descending powers
                cost = snap_cost_from_coeffs(
                    c[:, :, ::-1].transpose(0, 2, 1), np.asarray(out.delta_t)
                )
            err = "" if cost is None else f"{abs(cost - ref_cost) / ref_cost:14.1e}"
            ratio = f"{sec / base:13.2f}" if base else f"{'':13s}"
            print(f"{n:6d} {name:34s} {sec * 1e3:11.4f} {ratio} {err}")
        print()


if __name__ == "__main__":
    main()
