"""Firmware-loop flight cost: a 10 s flight in the onboard and offboard loops (the firmware's
C code ticked at 1 kHz from Python) against the direct loop (compiled) in the same run, and
what the Python glue around the firmware costs per tick.

The per-tick split times, over the same number of ticks: the firmware's own calls alone
(controller, power distribution and cap on fixed structs: the C floor plus SWIG's call
overhead) and the state conversion into the firmware's structs (``set_state``), both on the
ticks the controller computes on (Mellinger: every other one, ``FirmwareController.idle_at``),
and the compiled plant step on every tick; the rest of a tick (reference bookkeeping, the high-level commander
every 10 ticks, logging) is what remains of the measured flight. Medians of --repeats.

    python -m quadlab.experiments.benchmarks.bench_firmware [--repeats N]
"""

from __future__ import annotations

import argparse

import numpy as np
from quadlab.control import CRAZYFLIE, State
from quadlab.control import _kernels as K
from quadlab.control.firmware import FirmwareController, firmware_module
from quadlab.control.flight_setup import FlightSetup, Link
from quadlab.control.loops import fly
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
    # the per-tick split of the firmware loop (Mellinger onboard)
    ticks = int(tf * 1000)
    fw = firmware_module()
    fc = FirmwareController("mellinger", CRAZYFLIE)
    s = State.hover(np.array([0.0, 0.0, 1.0]), CRAZYFLIE.hover_rotor_speed).pack()
    fc.set_state(s)
    fc.set_full_state(s[0:3], np.zeros(3), np.zeros(3), np.zeros(3), 0.0, np.zeros(3))
    m, c, sp, se, st = fc._m, fc.control, fc.setpoint, fc.sensors, fc.state
    unc, pwm = fw.motors_thrust_uncapped_t(), fw.motors_thrust_pwm_t()

    # a loop calls the controller on the ticks it computes on only (FirmwareController.idle_at:
    # Mellinger's even ticks), so the split counts those calls over the same ticks
    busy = [k for k in range(ticks) if not fc.idle_at(k)]

    def firmware_only():
        for k in busy:
            fw.controllerMellinger(m, c, sp, se, st, k)
            fw.powerDistribution(c, unc)
            fw.powerDistributionCap(unc, pwm)

    def conversion():
        for _ in busy:
            fc.set_state(s)

    p = CRAZYFLIE.vector()
    f = np.full(4, CRAZYFLIE.mass * 9.81 / 4)
    wind = np.zeros(3)

    def plant():
        x = s
        for _ in range(ticks):
            x, _ = K.plant_step(x, f, p, wind, 1e-3, 1, 30.0)

    total = walls["onboard:mellinger"] / ticks
    parts = {
        "firmware calls (controller, power distribution, cap)": median_time(firmware_only, 3)
        / ticks,
        "state into the firmware's structs (set_state)": median_time(conversion, 3) / ticks,
        "plant step (compiled RK4, 1 ms)": median_time(plant, 3) / ticks,
    }
    print(f"per tick of onboard:mellinger: {total * 1e6:.1f} us in all")
    for n, v in parts.items():
        print(f"  {n:54s} {v * 1e6:6.1f} us")
    print(
        f"  {'the rest (setpoints, reading motors, logging, checks)':54s} {(total - sum(parts.values())) * 1e6:6.1f} us"
    )


if __name__ == "__main__":
    main()
