"""``quadlab replay LOG [--vehicle V.json] [--controller C] [--estimate-error |
--true-state] [--trim | --no-com-offset] [--thrust-envelope [--spread F]] [--csv SIM.csv]
[--plot P.png] [--json]``: a recorded flight's setpoints flown again by the firmware's
controller on quadlab's plant, and the simulation against the real flight
(``control.replay``; the envelope over the vehicle's thrust spread, or ``--spread``:
``control.replay_envelope``)."""

from __future__ import annotations

import argparse

import numpy as np
from quadlab.experiments.results import strict_json


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``replay`` command."""
    from quadlab.control.firmware import FIRMWARE_CONTROLLERS

    p = sub.add_parser(
        "replay",
        help="replay a recorded flight's setpoints through the firmware's controller on "
        "quadlab's plant; simulated against real",
    )
    p.add_argument("log", metavar="LOG", help="a NanoBench flight (CSV, plain or .gz)")
    p.add_argument("--vehicle", default=None, metavar="V.json", help="a calibrated vehicle file")
    p.add_argument(
        "--controller",
        default=None,
        choices=FIRMWARE_CONTROLLERS,
        help="the firmware controller (default: the log's)",
    )
    seen = p.add_mutually_exclusive_group()
    seen.add_argument(
        "--estimate-error",
        dest="estimate_error",
        action="store_const",
        const=True,
        default=None,
        help="the controller sees the logged estimate's error against motion capture, as the "
        "real one flew on the estimate (the default wherever the log has the on-board "
        "estimate; given, a log without one is an error)",
    )
    seen.add_argument(
        "--true-state",
        dest="estimate_error",
        action="store_const",
        const=False,
        help="the controller sees the simulated state itself, without the estimate's error",
    )
    p.add_argument(
        "--no-warm-up",
        action="store_true",
        help="start the controller empty at the airborne phase (by default it is first run "
        "on the logged states from where the real one began, on the ground once the "
        "setpoints stream, over the take-off, so its integrators start as the real one's did)",
    )
    balance = p.add_mutually_exclusive_group()
    balance.add_argument(
        "--trim",
        action="store_true",
        help="the plant's motors make the flight's motor trim (read off its take-off: "
        "quadlab log shows it), so they reach full duty where the real ones did",
    )
    balance.add_argument(
        "--no-com-offset",
        action="store_true",
        help="put the plant's centre of mass at the rotors' centre (by default it sits "
        "where the take-off's duty imbalance puts it, 0.2-2 mm off on the shared flights)",
    )
    p.add_argument(
        "--thrust-envelope",
        action="store_true",
        help="replay again with the vehicle's thrust curve scaled by its flight-to-flight "
        "spread either way (needs --vehicle with thrust_spread): whether the replay's error "
        "is the flight's thrust on the day (control.replay_envelope)",
    )
    p.add_argument(
        "--spread",
        type=float,
        default=None,
        metavar="F",
        help="with --thrust-envelope: scale the curve by 1 -+ F instead (a fraction in "
        "(0, 0.5); default the vehicle file's thrust_spread), e.g. to see how finely a "
        "flight at full duty hangs on its thrust",
    )
    p.add_argument(
        "--csv",
        default=None,
        metavar="SIM.csv",
        help="write the simulated states: t (the log's clock), x, y, z, vx, vy, vz, the "
        "quaternion, body rates and rotor thrusts",
    )
    p.add_argument(
        "--plot", default=None, metavar="P.png", help="real and simulated paths and z(t)"
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_replay)


def _replay(args: argparse.Namespace) -> int:
    from quadlab.control.calibration import read_vehicle
    from quadlab.control.flightlogs import read_log
    from quadlab.control.replay import replay
    from quadlab.control.replay_envelope import thrust_envelope
    from quadlab.experiments.cli import UsageError

    if args.spread is not None and not args.thrust_envelope:
        raise UsageError("--spread goes with --thrust-envelope")
    vehicle = read_vehicle(args.vehicle) if args.vehicle else None
    if args.thrust_envelope and (
        vehicle is None or (vehicle.thrust_spread is None and args.spread is None)
    ):
        raise UsageError(
            "--thrust-envelope needs --vehicle with a thrust_spread (quadlab calibrate on "
            "two flights or more writes it) or --spread"
        )
    rec = read_log(args.log)
    opts = {
        "controller": args.controller,
        "estimate_error": args.estimate_error,
        "warm_up": not args.no_warm_up,
        "trim": args.trim,
        "com_offset": not args.no_com_offset,
    }
    res = replay(rec, vehicle=vehicle, **opts)
    env = None
    if args.thrust_envelope:
        env = thrust_envelope(
            rec, vehicle, args.spread, nominal_m=res.metrics["position_rmse_m"], **opts
        )
    if args.csv:
        cols, rows = res.table()
        np.savetxt(args.csv, rows, delimiter=",", header=",".join(cols), comments="", fmt="%.9f")
    if args.plot:
        _plot(rec, res, args.plot)
    m = res.metrics
    doc = {
        "log": args.log,
        "controller": res.controller,
        "vehicle": args.vehicle,
        "warm_up": not args.no_warm_up,
        "estimate_error": res.estimate_error,
        "trim": args.trim,
        "motor_trim": None if res.motor_trim is None else list(res.motor_trim),
        "com_offset_m": None if res.com_offset is None else list(res.com_offset),
        **m,
        "thrust_envelope": None if env is None else env.as_dict(),
        "replay_wall_time_s": res.wall_time,
    }
    if args.json:
        print(strict_json(doc))
    else:
        ax = ", ".join(f"{v:.3f}" for v in m["position_rmse_axis_m"])
        print(
            f"{rec.source} ({res.controller}, {res.window[1] - res.window[0]:.1f} s airborne): "
            f"simulated against real {m['position_rmse_m']:.3f} m RMS (x, y, z {ax}), "
            f"{m['position_max_m']:.3f} m at most, {m['position_rmse_first_10s_m']:.3f} m over "
            f"the first 10 s; tracking error RMS real {m['tracking_rms_real_m']:.3f} m, "
            f"simulated {m['tracking_rms_sim_m']:.3f} m" + (" (DIVERGED)" if res.diverged else "")
        )
        print(
            "the controller saw the logged estimate's error"
            if res.estimate_error
            else "the controller saw the true state"
        )
        if res.com_offset is not None:
            cx, cy = (1e3 * c for c in res.com_offset)
            print(f"the centre of mass {cx:.2f}, {cy:.2f} mm (x, y) off the rotors' centre")
        if m["full_duty_s"]:
            print(f"the real flight had a motor at full duty for {m['full_duty_s']:.2f} s")
        if env is not None:
            lo, hi = env.position_rmse_m
            print(
                f"thrust x{env.scales[0]:.3f} / x{env.scales[1]:.3f} ("
                + ("the vehicle's flight-to-flight spread" if args.spread is None else "--spread")
                + f"): {lo:.3f} / {hi:.3f} m RMS, moved {env.moved_m:.3f} m"
            )
    return 1 if res.diverged else 0


def _plot(rec, res, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    w = (rec.t >= res.window[0]) & (rec.t <= res.window[1])
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2))
    a.plot(rec.position[w, 0], rec.position[w, 1], label="real (motion capture)")
    a.plot(res.states[:, 0], res.states[:, 1], label="simulated", alpha=0.8)
    a.plot(rec.setpoint_position[w, 0], rec.setpoint_position[w, 1], ":", label="setpoint")
    a.set_xlabel("x (m)")
    a.set_ylabel("y (m)")
    a.set_aspect("equal", adjustable="datalim")
    a.legend(fontsize=8)
    t0 = res.window[0]
    b.plot(rec.t[w] - t0, rec.position[w, 2], label="real")
    b.plot(res.t - t0, res.states[:, 2], label="simulated", alpha=0.8)
    b.plot(rec.t[w] - t0, rec.setpoint_position[w, 2], ":", label="setpoint")
    b.set_xlabel("t (s) from the replay's start")
    b.set_ylabel("z (m)")
    b.legend(fontsize=8)
    fig.suptitle(
        f"{rec.source.split('/')[-1]}: replay ({res.controller}); data: NanoBench (Ullah and "
        "Baca 2026, BSD-3)",
        fontsize=9,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
