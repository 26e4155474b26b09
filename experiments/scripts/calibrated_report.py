"""Flight-ready for the drone the logs recorded? The flight-ready trajectory of each map for
quadlab's default vehicle (today's figures) beside the one for a calibrated vehicle
(``quadlab calibrate``'s file) at each end of its calibration's battery range, across the
lab's loops (the default set), across the direct and onboard Mellinger loops (ONBOARD) and
across the direct loop alone; and across ONBOARD once more with the drone's Mellinger set
for it (``ctrlMel.massThrust`` from ``firmware.mellinger_hover_mass_thrust``).

For each map, vehicle, battery and set: the flight time, peak speed and peak collective
thrust (N, and over the loop's ceiling) of the flight-ready trajectory, or why there is
none (``experiments.pipeline.loop_limits`` refuses a drone whose thrust fraction cannot
hold its weight; the scenario set may fail).

    python -m quadlab.experiments.scripts.calibrated_report VEHICLE.json MAP [MAP ...]
        [--json OUT]

The vehicle file comes from the NanoBench flights in ``../shared/flight-logs`` (Ullah and
Baca, "NanoBench: A Multi-Task Benchmark Dataset for Nano-Quadrotor System Identification,
Control, and State Estimation", arXiv 2603.09908, 2026; BSD-3-Clause):
``quadlab calibrate ../shared/flight-logs/nanobench/*.csv.gz --out vehicle.json``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from quadlab.control.calibration import read_vehicle, vehicle_params
from quadlab.control.firmware import mellinger_hover_mass_thrust
from quadlab.control.scenarios import default_setups
from quadlab.experiments.pipeline import make_trajectory
from quadlab.experiments.results import strict_json
from quadlab.maps import load_world
from quadlab.maps.errors import QuadlabError
from quadlab.trajopt.limits import GRAVITY

ONBOARD = ("report", "onboard:mellinger")
"""The direct loop and the lab's onboard loop alone: Mellinger's thrust is not capped at a
full command (``control.firmware.UNCAPPED_COLLECTIVE``), so it gets the motors' full duty."""


def _one(world_path: str, setups: tuple[str, ...], vehicle: Any, spreads: dict) -> dict:
    t0 = time.perf_counter()
    world = load_world(world_path)
    row: dict[str, Any] = {"map": world.name, "setups": list(setups)}
    try:
        res = make_trajectory(
            world,
            "min-snap",
            optimize_time=True,
            trackable_by=setups,
            vehicle=vehicle,
            spreads=spreads or None,
        )
    except QuadlabError as exc:
        return {**row, "flight_ready": False, "reason": str(exc), "wall_time": _since(t0)}
    s = res.summary()
    mass = 0.030 if vehicle is None else vehicle.mass
    peak = s["peak_thrust_ratio"] * res.limits.max_thrust_accel * mass
    return {
        **row,
        "flight_ready": True,
        "duration": res.trajectory.duration,
        "peak_speed": s["peak_speed"],
        "peak_thrust_n": peak,
        "peak_thrust_g": peak / (mass * GRAVITY),
        "ceiling_n": res.limits.max_thrust_accel * mass,
        "peak_over_ceiling": s["peak_thrust_ratio"],
        "point_mass_limit": s.get("point_mass_limit"),
        "rounds": s.get("rounds"),
        "wall_time": _since(t0),
    }


def _since(t0: float) -> float:
    return time.perf_counter() - t0


def run(vehicle_file: str, maps: list[str]) -> dict[str, Any]:
    """The rows of every map x (default, calibrated at low and high battery) x set."""
    cal = read_vehicle(vehicle_file)
    lo, hi = cal.battery_range or (cal.default_battery, cal.default_battery)
    vehicles: list[tuple[str, Any, dict]] = [("default", None, {})]
    for vb in dict.fromkeys((lo, hi)):
        veh, spreads = vehicle_params(vehicle_file, vb)
        vehicles.append((f"calibrated {vb:.2f} V", veh, spreads))
    rows = []
    for m in maps:
        for label, veh, spreads in vehicles:
            for setups in dict.fromkeys((default_setups(), ONBOARD, ("report",))):
                rows.append({"vehicle": label, **_one(m, setups, veh, spreads)})
            if veh is not None and veh.mellinger_mass_thrust is None:
                try:  # the drone's Mellinger set for it (ctrlMel.massThrust)
                    tuned = veh.with_changes(mellinger_mass_thrust=mellinger_hover_mass_thrust(veh))
                except QuadlabError:
                    continue
                rows.append(
                    {
                        "vehicle": f"{label}, massThrust {tuned.mellinger_mass_thrust:.0f}",
                        **_one(m, ONBOARD, tuned, spreads),
                    }
                )
    return {
        "vehicle_file": vehicle_file,
        "mass": cal.mass,
        "battery_range": [lo, hi],
        "thrust_ceiling_n": {f"{vb:.2f}": cal.max_thrust(vb) for vb in (lo, hi)},
        "rows": rows,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("vehicle")
    ap.add_argument("maps", nargs="+")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    try:
        doc = run(args.vehicle, args.maps)
    except QuadlabError as exc:  # a bad map or vehicle file: one line, exit 2
        print(f"calibrated_report: {str(exc).splitlines()[0]}", file=sys.stderr)
        return 2
    for r in doc["rows"]:
        head = f"{r['map']:14s} {r['vehicle']:18s} {'+'.join(r['setups']):38s}"
        if r["flight_ready"]:
            print(
                f"{head} {r['duration']:.2f} s, peak {r['peak_speed']:.2f} m/s, "
                f"{r['peak_thrust_n']:.3f} N ({r['peak_thrust_g']:.2f} g, "
                f"{r['peak_over_ceiling']:.0%} of {r['ceiling_n']:.3f} N)"
            )
        else:
            print(f"{head} none: {r['reason'].splitlines()[0][:150]}")
    if args.json:
        Path(args.json).write_text(strict_json(doc) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
