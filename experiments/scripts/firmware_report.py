"""Will the drone fly it? The lab's command, its Crazyflie file, and that file flown in every
loop of the lab.

For each map: ``quadlab trajectory MAP --kind min-snap --optimize-time --csv ... --crazyflie
cf.csv`` (the command the lab runs; by default flown first in the direct loop and, with the
firmware bindings, certified across the lab's onboard and offboard loops' scenarios, and
planned against the firmware's thrust ceiling), then ``cf.csv`` read back as the drone receives it and flown
(contact radius 0, so every flight has a clearance):

- onboard, by the firmware's Mellinger and Lee controllers tracking the firmware planner's
  float32 evaluation, in quadlab's dynamics and in RotorPy's (``RotorPyPlant``: the same
  firmware code, an independent integrator and vehicle model implementation);
- offboard, the report's controller at 100 Hz through a 15 ms link to the firmware's
  Mellinger attitude controller;
- direct, the report's controller commanding rotor speeds (today's figures).

Each row gives the pieces and bytes of the file, each flight's time (s), exact flown
clearance (m), whether it stayed in the room, and the largest distance between the quadlab
and RotorPy flights of the same onboard controller.

    python -m quadlab.experiments.scripts.firmware_report MAP [MAP ...] [--json OUT] [--no-rotorpy]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from quadlab.control import CRAZYFLIE
from quadlab.control.loops import fly
from quadlab.control.scenarios import LAB_LOOPS
from quadlab.control.simulator import FlightLog
from quadlab.control.tracking import tracking_controllers
from quadlab.experiments.results import strict_json
from quadlab.maps import World, load_world
from quadlab.trajopt.trajectory_files import read_trajectory

LOOPS = tracking_controllers((*LAB_LOOPS, "onboard:lee", "direct:report"))
"""The lab's firmware loops (the offboard one through the lab's 100 Hz, 15 ms link), the
firmware's Lee controller (flown here nominally; left out of the default scenario set, see
``control.scenarios.LAB_LOOPS``) and the direct loop."""


def _row(world: World, log: FlightLog) -> dict[str, Any]:
    return {
        "status": log.status,
        "flight_time": log.flight_time,
        "min_clearance": log.min_clearance,
        "inside_room": bool(np.all(world.contains(log.positions))),
        "wall_time": log.wall_time,
    }


def report_map(source: str, margin: float = 0.25, rotorpy: bool = True) -> dict[str, Any]:
    """One map's row (see the module docstring)."""
    from quadlab.control.rotorpy_adapter import RotorPyPlant
    from quadlab.experiments.cli import main

    world = load_world(source)
    with tempfile.TemporaryDirectory() as d:
        cf = Path(d) / "cf.csv"
        args = ["trajectory", source, "--kind", "min-snap", "--optimize-time"]
        args += ["--margin", str(margin), "--csv", str(Path(d) / "t.csv")]
        args += ["--crazyflie", str(cf), "--json"]
        out = io.StringIO()
        t0 = time.perf_counter()
        with contextlib.redirect_stdout(out):
            rc = main(args)
        generation = time.perf_counter() - t0
        if rc != 0:
            return {"map": world.name, "error": f"quadlab trajectory exited {rc}"}
        summary = json.loads(out.getvalue())
        uploaded = read_trajectory(cf)
    row: dict[str, Any] = {
        "map": world.name,
        "kind": summary["kind"],
        "duration": summary["duration"],
        "generation_time": generation,
        "trackable_by": list(summary.get("scenario_setups", [])),
        "crazyflie": summary["crazyflie"],
        "peak_thrust_ratio": summary["peak_thrust_ratio"],
    }
    logs = {n: fly(uploaded, world, s, robot_radius=0.0) for n, s in LOOPS.items()}
    row["flights"] = {n: _row(world, g) for n, g in logs.items()}
    if rotorpy:
        for name in ("onboard:mellinger", "onboard:lee"):
            theirs = fly(
                uploaded, world, LOOPS[name], robot_radius=0.0, plant=RotorPyPlant(CRAZYFLIE)
            )
            ours = logs[name]
            n = min(len(ours.t), len(theirs.t))
            row["flights"][f"{name} (RotorPy)"] = {
                **_row(world, theirs),
                "max_distance_to_quadlab": float(
                    np.linalg.norm(ours.positions[:n] - theirs.positions[:n], axis=1).max()
                ),
            }
    row["keeps_margin_everywhere"] = all(
        f["status"] == "completed" and f["min_clearance"] >= margin and f["inside_room"]
        for f in row["flights"].values()
    )
    return row


def main(argv: list[str] | None = None) -> int:
    """Print one line per map and loop; exit 1 when a flight breaks the margin."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("maps", nargs="+")
    ap.add_argument("--margin", type=float, default=0.25)
    ap.add_argument("--json", default=None, help="write the rows here")
    ap.add_argument("--no-rotorpy", action="store_true", help="skip the RotorPy-plant flights")
    args = ap.parse_args(argv)
    rows = []
    for m in args.maps:
        r = report_map(m, args.margin, rotorpy=not args.no_rotorpy)
        rows.append(r)
        if "error" in r:
            print(f"{r['map']}: {r['error']}")
            continue
        c = r["crazyflie"]
        print(
            f"{r['map']}: {r['kind']} {r['duration']:.2f} s, {c['pieces']} pieces "
            f"({c['bytes']} of {c['memory_bytes']} bytes"
            + (f", refit within {c['max_fit_error'] * 1e3:.3f} mm" if c["refit"] else "")
            + f"), generated in {r['generation_time']:.1f} s"
        )
        for n, f in r["flights"].items():
            agree = f.get("max_distance_to_quadlab")
            print(
                f"  {n:26s} {f['status']:9s} {f['flight_time']:6.3f} s  clearance "
                f"{f['min_clearance']:.3f} m  {'in room' if f['inside_room'] else 'LEFT ROOM'}"
                + (f"  (RotorPy vs quadlab {agree:.1e} m)" if agree is not None else "")
            )
    if args.json:
        Path(args.json).write_text(strict_json(rows) + "\n", encoding="utf-8")
    return 0 if all(r.get("keeps_margin_everywhere") for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
