"""Trackable trajectories against their baselines: flown by quadlab's controller in quadlab's
simulator and by RotorPy's SE3Control (default gains) in RotorPy's simulator.

For each map: the baseline (the report's settings, constant velocity at 1 m/s on the dense
A* path with a 0.25 m margin, flown by the report's controller; where that flight comes
closer than the margin, the report's remedy of a larger planning margin), the trackable optimised
trajectory (``make_trajectory(..., optimize_time=True, trackable_by=("report", "rotorpy"))``),
its flight time in quadlab, the exact clearance of RotorPy's flown polyline and whether it
stayed inside the bounds, the time-optimal bound along the trajectory's path (the exact
thrust ball of ``trajopt.phase_plane``, the limits' thrust) and the speed-ups over the
report's settings (the issue's measure) and over their safe remedy. Needs the ``test``
extra (rotorpy).

    python -m quadlab.experiments.trackable_report MAP [MAP ...] [--json OUT]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np
from quadlab.control import simulate
from quadlab.control.simulator import time_at_goal
from quadlab.experiments.pipeline import AGGRESSIVE_LIMITS, make_trajectory
from quadlab.experiments.results import strict_json
from quadlab.maps import World, load_world
from quadlab.planners import plan
from quadlab.trajopt import constant_velocity


def baseline_flight(world: World, margin: float = 0.25) -> dict[str, Any]:
    """The report's settings on ``world``: status, flight time (s) and flown clearance (m),
    flown through any contact (contact radius 0, so a flight that comes closer than the
    margin still has a time), and, where that flight comes closer than ``margin``, the
    report's remedy: the smallest planning margin (1 cm steps, up to margin + 0.2 m) whose
    flight keeps ``margin`` (``safe_margin``, ``safe_flight_time``; nan if none)."""
    rows = {}
    for k in range(21):
        m = round(margin + 0.01 * k, 3)
        traj = constant_velocity(plan(world, margin=m).path, 1.0)
        s = simulate(traj, world, robot_radius=0.0).summary()
        rows[m] = s
        if s["success"] and s["min_clearance"] >= margin:
            break
    first = rows[margin]
    last_margin, last = list(rows.items())[-1]
    safe = last["success"] and last["min_clearance"] >= margin
    return {
        **{k: first[k] for k in ("status", "flight_time", "min_clearance")},
        "safe_margin": last_margin if safe else float("nan"),
        "safe_flight_time": last["flight_time"] if safe else float("nan"),
    }


def rotorpy_flight(world: World, trajectory: Any) -> dict[str, Any]:
    """RotorPy's SE3Control in RotorPy's simulator (500 Hz): exit, exact clearance of the
    flown polyline (m), inside the bounds, flight time (s, the simulator's settle rule)."""
    from quadlab.control.rotorpy_adapter import fly_in_rotorpy

    res = fly_in_rotorpy(trajectory, world, sim_rate=500.0, safety_margin=0.0)
    x = res["state"]["x"]
    return {
        "exit": str(res["exit"]),
        "min_clearance": float(world.segment_clearance(x[:-1], x[1:]).min()),
        "inside_bounds": bool(np.all(world.contains(x))),
        "flight_time": time_at_goal(res["time"], x, world.goal),
    }


def report_map(source: str, margin: float = 0.25) -> dict[str, Any]:
    """One map's row (see the module docstring)."""
    from quadlab.trajopt.phase_plane import phase_plane_bound

    world = load_world(source)
    base = baseline_flight(world, margin)
    t0 = time.perf_counter()
    res = make_trajectory(
        world, "min-snap", margin=margin, optimize_time=True, trackable_by=("report", "rotorpy")
    )
    gen = time.perf_counter() - t0
    ours = simulate(res.trajectory, world).summary()
    bound = phase_plane_bound(res.trajectory, AGGRESSIVE_LIMITS.thrust_accel)
    s = res.summary()
    return {
        "map": world.name,
        "baseline": base,
        "kind": res.kind,
        "settings": {k: s[k] for k in ("clearance_weight", "approach", "allowance")},
        "duration": res.trajectory.duration,
        "bound": bound,
        "generation_time": gen,
        "quadlab": {k: ours[k] for k in ("status", "flight_time", "min_clearance")},
        "rotorpy": rotorpy_flight(world, res.trajectory),
        "speedup": base["flight_time"] / ours["flight_time"],
        "speedup_over_safe": base["safe_flight_time"] / ours["flight_time"],
        "flight_over_bound": ours["flight_time"] / bound,
    }


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("maps", nargs="+", help="bundled names or JSON paths")
    ap.add_argument("--margin", type=float, default=0.25)
    ap.add_argument("--json", default=None, help="write the rows here")
    args = ap.parse_args(argv)
    rows = []
    for m in args.maps:
        r = report_map(m, args.margin)
        rows.append(r)
        b, q, rp = r["baseline"], r["quadlab"], r["rotorpy"]
        print(
            f"{r['map']}: report's settings {b['status']} in {b['flight_time']:.2f} s "
            f"({b['min_clearance']:.3f} m), safe at {b['safe_margin']:.2f} m in "
            f"{b['safe_flight_time']:.2f} s | {r['kind']} {r['duration']:.2f} s "
            f"({r['duration'] / r['bound']:.2f}x bound), quadlab flight {q['flight_time']:.2f} s "
            f"({r['flight_over_bound']:.2f}x bound, {r['speedup']:.2f}x faster, "
            f"{r['speedup_over_safe']:.2f}x the safe baseline), clearance "
            f"{q['min_clearance']:.3f} m | RotorPy: clearance "
            f"{rp['min_clearance']:.3f} m, inside bounds {rp['inside_bounds']}, flight "
            f"{rp['flight_time']:.2f} s | generated in {r['generation_time']:.1f} s",
            flush=True,
        )
    if args.json:
        Path(args.json).write_text(strict_json(rows) + "\n")


if __name__ == "__main__":
    main()
