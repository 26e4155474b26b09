"""Firmware-loop flight cost: a 10 s flight in the onboard and offboard loops (the firmware's
C code ticked at 1 kHz, compiled: ``control._firmware_kernel``) against the direct loop
(compiled, 500 Hz) in the same run; then the onboard Mellinger tick against its peer, the
same flight ticked from Python through SWIG's accessors (``firmware.AccessorController``,
how quadlab drove the firmware before), and the plant step alone. Medians of --repeats.

    python -m quadlab.experiments.benchmarks.bench_firmware [--repeats N]
"""

from __future__ import annotations

import argparse

import numpy as np
from quadlab.control import CRAZYFLIE, State
from quadlab.control import _kernels as K
from quadlab.control.firmware import AccessorController, FirmwarePlanner, firmware_module
from quadlab.control.flight_setup import FlightSetup, Link
from quadlab.control.loops import fly, upload_rows
from quadlab.experiments.benchmarks.timing import median_time
from quadlab.trajopt import min_snap


def flight_10s():
    """A 10 s minimum-snap flight through seeded waypoints."""
    rng = np.random.default_rng(0)
    w = np.vstack([[0, 0, 1], rng.uniform([-2, -2, 0.7], [2, 2, 1.8], (6, 3))])
    tr = min_snap(w, speed=1.0)
    return min_snap(w, tr.durations * 10.0 / tr.duration)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    firmware_module()
    tr = flight_10s()
    tf = 10.0
    setups = {
        "direct:report (compiled, 500 Hz)": FlightSetup(),
        "onboard:mellinger": FlightSetup("onboard", "mellinger"),
        "onboard:lee": FlightSetup("onboard", "lee"),
        "offboard:report (100 Hz, 15 ms)": FlightSetup(
            "offboard", "report", link=Link(latency=0.015)
        ),
    }
    for s in setups.values():  # compile / load kernels, warm the structs
        fly(tr, None, s, t_final=0.5)
    print(f"trajectory: {tr.duration:.1f} s, {tr.num_segments} pieces; medians of {args.repeats}")
    walls = {}
    for name, s in setups.items():
        walls[name] = median_time(lambda s=s: fly(tr, None, s, t_final=tf), args.repeats)
    base = walls["direct:report (compiled, 500 Hz)"]
    for name, w in walls.items():
        print(
            f"  {name:34s} {w * 1e3:8.1f} ms for {tf:.0f} s flown ({tf / w:6.1f}x real time, "
            f"{w / base:5.1f}x the direct loop)"
        )
    # the compiled tick against the same flight ticked through SWIG's accessors
    ticks = int(tf * 1000)
    times = np.arange(ticks + 1) * 1e-3
    p = CRAZYFLIE.vector()
    wind = np.zeros(3)
    s0 = State.hover(np.asarray(tr.evaluate(0.0))[:3], CRAZYFLIE.hover_rotor_speed).pack()

    def accessor_flight() -> None:
        fc = AccessorController("mellinger", CRAZYFLIE)
        planner = FirmwarePlanner(upload_rows(tr)[0])
        planner.start(0.0)
        evals, valid = planner.goals(times[:ticks:10])
        s, f = s0, np.full(4, CRAZYFLIE.mass * 9.81 / 4)
        for k in range(ticks):
            if k % 10 == 0 and valid[k // 10]:
                ev = evals[k // 10]
                fc.set_full_state(ev[0:3], ev[3:6], ev[6:9], ev[9:12], ev[15], ev[12:15])
            if k % 2 == 0:  # Mellinger's computing ticks
                fc.set_state(s)
                f = CRAZYFLIE.firmware_thrust(fc.step(k))
            s, _ = K.plant_step(s, f, p, wind, 1e-3, 1, 30.0)

    def plant() -> None:
        x, f = s0, np.full(4, CRAZYFLIE.mass * 9.81 / 4)
        for _ in range(ticks):
            x, _ = K.plant_step(x, f, p, wind, 1e-3, 1, 30.0)

    compiled = walls["onboard:mellinger"] / ticks
    peer = median_time(accessor_flight, args.repeats) / ticks
    print("per tick of onboard:mellinger (the same 10 s flight):")
    print(
        f"  {'compiled tick (fly: the whole flight, logging included)':62s} {compiled * 1e6:6.1f} us"
    )
    print(
        f"  {'through SWIG accessors (AccessorController, the tick loop only)':62s} "
        f"{peer * 1e6:6.1f} us ({peer / compiled:4.1f}x)"
    )
    print(
        f"  {'the plant step alone, called from Python (compiled RK4, 1 ms)':62s} "
        f"{median_time(plant, 3) / ticks * 1e6:6.1f} us"
    )


if __name__ == "__main__":
    main()
