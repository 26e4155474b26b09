"""From a real flight to a trajectory certified for that drone, in five steps through the
library (the command-line equivalents are in README.md, "Real flights"):

1. read a recorded flight (``control.flightlogs.read_log``) and say what it holds;
2. calibrate the drone on the official split's training flights, judged on the held-out
   ones, as ``quadlab calibrate`` does (``control.calibration.calibrate``): the thrust curve
   (``calibration.thrust``), the estimate error and the worst motor trim its scenario set
   flies, the motor lag, rotor drag and the drag's height above the centre of mass
   (``calibration.body``), and how much farther off their paths the real flights flew than
   their replays (``calibration.tracking``, the scenario set's tracking scale);
3. replay the held-out flight through its firmware controller on the calibrated drone
   (``control.replay``): simulated against real;
4. make the drone a ``VehicleParams`` on a battery (``VehicleFile.params``) and the scenario
   set's spreads from the calibration (``VehicleFile.scenario_spreads``);
5. plan the flight-ready trajectory for that drone and read its certificate.

    python -m quadlab.experiments.scripts.real_flight_example [MAP] [--battery V]

Data: NanoBench (Ullah and Baca, "NanoBench: A Multi-Task Benchmark Dataset for
Nano-Quadrotor System Identification, Control, and State Estimation", arXiv 2603.09908,
2026; BSD 3-Clause), read from ``../shared/flight-logs/nanobench``.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from quadlab.control.calibration.calibrate import calibrate
from quadlab.control.flightlogs import read_log, read_usable
from quadlab.control.flightlogs.splits import split
from quadlab.control.replay import replay
from quadlab.experiments.pipeline import make_trajectory
from quadlab.maps import load_world

NANOBENCH = Path(__file__).resolve().parents[2].parent / "shared" / "flight-logs" / "nanobench"
FLIGHT = "mellinger_B9_trefoil_slow_rep2.csv.gz"
"""A held-out Mellinger flight."""


def run(world_path: str, battery: float | None = None, folder: str | Path = NANOBENCH) -> dict:
    """The five steps on the map ``world_path`` with the NanoBench flights in ``folder``;
    returns their figures (SI units)."""
    folder = Path(folder)
    rec = read_log(folder / FLIGHT)  # 1
    held = rec.phase("airborne")
    train, test = split(folder)  # 2
    train_recs, _ = read_usable(train)
    test_recs, _ = read_usable(test)
    cal = calibrate(train_recs, test_recs)
    vfile, tracking = cal.vehicle, cal.tracking
    res = replay(rec, vehicle=vfile)  # 3
    vb = battery if battery is not None else vfile.battery_range[1]
    vehicle, spreads = vfile.params(vb), vfile.scenario_spreads()  # 4
    world = load_world(world_path)  # 5
    out: dict[str, Any] = {
        "flight": {"controller": rec.controller, "airborne_s": [held.start, held.end]},
        "calibration": {
            "thrust_ratio": vfile.thrust_ratio,
            "held_out_az_rmse": vfile.residuals["held_out"]["mean"],
            "battery_range": list(vfile.battery_range or ()),
            "motor_time_constant": vfile.motor_time_constant,
            "rotor_drag_scale": vfile.rotor_drag_scale,
            "rotor_height": vfile.rotor_height,
            "tracking_scale": tracking.scale,
            "tracking_covers_held_out": tracking.covers_held_out(),
        },
        "replay": {k: res.metrics[k] for k in ("position_rmse_m", "tracking_rms_real_m")},
        "vehicle": {"battery": vb, "max_thrust_n": vehicle.max_thrust, **spreads},
    }
    res_t = make_trajectory(
        world,
        "min-snap",
        optimize_time=True,
        trackable_by=("report",),
        vehicle=vehicle,
        spreads=spreads,
    )
    cert = res_t.options["certificate"]
    out["trajectory"] = {
        "duration": res_t.trajectory.duration,
        "flight_ready": cert["flight_ready"],
        "scenarios": cert["scenarios"],
        "certified_vehicle": cert["vehicle"],
    }
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("map", nargs="?", default="lab_maze_1")
    ap.add_argument("--battery", type=float, default=None)
    args = ap.parse_args(argv)
    out = run(args.map, args.battery)
    c, r, v, t = out["calibration"], out["replay"], out["vehicle"], out["trajectory"]
    print(
        f"calibrated: {c['thrust_ratio']:.3f} of the firmware's thrust per command, "
        f"held-out vertical acceleration RMSE {c['held_out_az_rmse']:.3f} m/s^2; motor lag "
        f"{c['motor_time_constant'] * 1e3:.1f} ms, rotor drag x{c['rotor_drag_scale']:.2f} "
        f"{c['rotor_height'] * 100:.1f} cm above the centre of mass; real "
        f"flights up to {c['tracking_scale']:.2f}x as far off their paths as their replays"
    )
    print(
        f"replay of {FLIGHT} ({out['flight']['controller']}): {r['position_rmse_m']:.3f} m RMS "
        "from the real path"
    )
    print(
        f"on {v['battery']:.2f} V: {v['max_thrust_n']:.3f} N at full duty; flight-ready "
        f"{t['flight_ready']} over {t['scenarios']} scenarios, {t['duration']:.2f} s"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
