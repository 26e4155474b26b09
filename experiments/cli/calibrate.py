"""``quadlab calibrate LOGS... --out vehicle.json [--holdout LOGS...] [--mass KG] [--freewheel]
[--no-body] [--refine] [--json]``: fit the vehicle to real flights (``control.calibration``).

First the equation-error fit of the steady thrust curve: the firmware's cubic in v = vbat x
duty / 65535, scaled and offset, against the motion-capture vertical acceleration
(``calibration.thrust``; with ``--freewheel`` in the motor voltage a freewheel drop leaves),
then, unless ``--no-body``, the motor time constant and the rotor
drag by equation error too (``calibration.body``). With ``--refine``, then the
simulation-error refinement of the
motor lag, inertia and rotor drag on closed-loop replays of the training flights
(``calibration.refine``). Then, unless ``--no-tracking`` (and where the firmware bindings
are installed), each flight replayed once more to compare its real cross-track error with the
simulated one (``calibration.tracking``: the scenario set's ``tracking_scale``) and to give
the replay's position error, training against held out. It reports
the parameters with their spread, each flight's residual, and the held-out flights' against
the training ones. A log that cannot be used
(no airborne phase, no motion capture), or that repeats a flight already given (the shared
set's unprefixed twins, or a held-out flight also trained on), is named and left out; none
usable is bad input.
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np
from quadlab.experiments.results import strict_json

REPLAY_TARGET = 0.08
"""m: the replay error the report counts flights within (the issue's per-flight target)."""


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``calibrate`` command."""
    p = sub.add_parser(
        "calibrate",
        help="fit the vehicle's thrust curve to real flights (NanoBench logs) and write "
        "vehicle.json, with held-out figures",
    )
    p.add_argument("logs", nargs="+", metavar="LOG", help="flights to fit on")
    p.add_argument("--out", required=True, help="vehicle file to write (JSON)")
    p.add_argument("--holdout", nargs="*", default=[], metavar="LOG", help="flights to judge on")
    p.add_argument(
        "--mass",
        type=float,
        default=None,
        help="take-off mass, kg, stored beside the curve (not identifiable from flights; "
        "default NanoBench's stated 0.027)",
    )
    p.add_argument(
        "--freewheel",
        action="store_true",
        help="fit the motors' freewheel drop too: the cubic in the motor voltage vbat x duty "
        "- (1 - duty) V_f rather than the firmware's vbat x duty (held out on the shared "
        "flights: 0.238 against 0.268 m/s^2)",
    )
    p.add_argument(
        "--offset",
        choices=("middle", "least-squares"),
        default="middle",
        help="the curve's offset at the within-flight slope: the middle of the training "
        "flights' own thrust levels (default; the worst flight least off), or the samples' "
        "least squares (the lower mean acceleration error); without --freewheel",
    )
    p.add_argument(
        "--no-body",
        action="store_true",
        help="keep the default body's motor lag and rotor drag (default: fit both to the "
        "flights' accelerations)",
    )
    p.add_argument(
        "--refine",
        action="store_true",
        help="then fit the motor lag, inertia and rotor drag to closed-loop replays of the "
        "training flights (needs the firmware bindings; about 20 s on 24 flights)",
    )
    p.add_argument(
        "--no-tracking",
        action="store_true",
        help="skip replaying the flights to measure how much larger the real cross-track "
        "error is than the simulated one (the scenario set's tracking_scale; it needs the "
        "firmware bindings and is skipped, with a message, without them)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_calibrate)


def _calibrate(args: argparse.Namespace) -> int:
    from quadlab.control.calibration.calibrate import calibrate
    from quadlab.control.calibration.thrust import NANOBENCH_MASS
    from quadlab.control.errors import FlightLogError
    from quadlab.control.flightlogs import read_usable

    train, skipped = read_usable(args.logs)
    test, skipped_test = read_usable(args.holdout, besides=args.logs)
    for line in skipped + skipped_test:
        print(f"quadlab: left out: {line}", file=sys.stderr)
    if not train:
        raise FlightLogError("no usable flight to fit on (each was left out: see above)")
    if args.freewheel and args.offset != "middle":
        raise FlightLogError(
            "--offset: the freewheel fit is pooled least squares (no offset to pick)"
        )
    cal = calibrate(
        train,
        test,
        mass=NANOBENCH_MASS if args.mass is None else args.mass,
        offset=args.offset,
        freewheel=args.freewheel,
        body=not args.no_body,
        refine=args.refine,
        # (--refine needs the bindings anyway, and says so itself before the tracking)
        tracking=not args.no_tracking and (args.refine or _firmware_or_say()),
    )
    veh, fit = cal.vehicle, cal.thrust
    body = refined = tracking = None
    if cal.body is not None:
        from quadlab.control.calibration.body import summary as body_summary

        body = body_summary(cal.body)
    if cal.refined is not None:
        from quadlab.control.calibration.refine import summary

        refined = summary(cal.refined)
    if cal.tracking is not None:
        from quadlab.control.calibration.tracking import summary as tracking_summary

        tracking = tracking_summary(cal.tracking)
    veh.write(args.out)
    hover = _mellinger_hover(veh)
    doc = {
        "out": args.out,
        **veh.as_dict(),
        "scale": fit.scale.tolist(),
        "scale_std": fit.scale_std.tolist(),
        "freewheel_drop_std": None if math.isnan(fit.freewheel_std) else fit.freewheel_std,
        "left_out": skipped + skipped_test,
        "body": body,
        "refine": refined,
        "tracking": tracking,
        "mellinger_hover_mass_thrust": hover,
        "flight_thrust_range": _thrust_range(fit),
    }
    if args.json:
        print(strict_json(doc))
    else:
        r = veh.residuals
        c = ", ".join(f"{x:.5f}" for x in veh.thrust_cubic)
        held = (
            f"{r['held_out']['mean']:.3f} mean / {r['held_out']['max']:.3f} max on "
            f"{len(test)} held out"
            if test
            else "no flight held out"
        )
        print(
            f"thrust per motor = {c} (c0..c3, N in "
            + ("v = vbat duty / 65535" if fit.freewheel is None else "the motor voltage")
            + ") at mass "
            f"{veh.mass:g} kg: {veh.thrust_ratio:.3f} of the firmware's curve plus "
            f"{fit.scale[1] * fit.mass * 1e3:.1f} mN ({_spread(fit.scale_std[0] / fit.scale[0])}"
            f"); vertical acceleration RMSE {r['train']['mean']:.3f} m/s^2 "
            f"mean on {len(train)} training flights, {held} -> {args.out}"
        )
        _print_levels(doc["flight_thrust_range"], veh)
        if fit.freewheel is not None:
            sd = "" if math.isnan(fit.freewheel_std) else f" +- {fit.freewheel_std:.2f}"
            print(
                f"freewheel drop {fit.freewheel:.3f}{sd} V: the cubic is in the motor voltage "
                "vbat x duty - (1 - duty) V_f (not the firmware's own structure)"
            )
        _print_mellinger_advice(hover)
        if veh.estimate_error is not None:
            cm = " / ".join(f"{x * 100:.1f}" for x in veh.estimate_error)
            print(
                f"on-board estimate against motion capture: {cm} cm (x / y / z), correlated "
                f"over {veh.estimate_error_time:.2f} s: flown by the scenario set"
            )
        if veh.motor_trim is not None:
            print(
                f"motor trim: the weakest motor made {veh.motor_trim:.1%} less than the "
                "four's mean on the worst training flight's take-off (the drone's ceiling as "
                "much below the curve's): flown by the scenario set"
            )
        if body is not None:
            held = body["held_out"]
            judged = (
                f"; held out {held['drag_mean']:.3f} (without drag {held['no_drag_mean']:.3f})"
                if held
                else ""
            )
            tau_std, drag_std = body["motor_time_constant_std"], body["rotor_drag_scale_std"]
            print(
                f"body: motor time constant {body['motor_time_constant'] * 1e3:.1f} ms"
                + (f" +- {tau_std * 1e3:.1f}" if math.isfinite(tau_std) else "")
                + f", rotor drag x{body['rotor_drag_scale']:.2f}"
                + (f" +- {drag_std:.2f}" if math.isfinite(drag_std) else "")
                + " of the default body's"
                + ("" if math.isfinite(tau_std) else " (one flight: no spread)")
                + "; horizontal body-frame force RMSE "
                f"{body['train']['drag_mean']:.3f} m/s^2 mean on the training flights (without "
                f"drag {body['train']['no_drag_mean']:.3f}){judged}"
            )
            h_std = body["rotor_height_std"]
            moment = (
                f"; held out {held['moment_mean'] * 1e3:.3f} (at the centre "
                f"{held['no_moment_mean'] * 1e3:.3f})"
                if held
                else ""
            )
            print(
                f"body: the rotor drag acts {body['rotor_height'] * 100:.2f} cm"
                + (f" +- {h_std * 100:.2f}" if math.isfinite(h_std) else "")
                + " above the centre of mass; slow roll/pitch torque RMSE "
                f"{body['train']['moment_mean'] * 1e3:.3f} mN m mean on the training flights "
                f"(at the centre {body['train']['no_moment_mean'] * 1e3:.3f}){moment}"
            )
        if refined is not None:
            ps = ", ".join(
                f"{k} {v['value']:.4g} +- {v['std']:.2g}" for k, v in refined["parameters"].items()
            )
            judged = refined.get("held_out", {}).get("mean")
            print(
                f"replay refinement: {ps}; replay RMSE over the first {refined['window_s']:g} s "
                f"{refined['train_before']['mean']:.3f} -> {refined['train']['mean']:.3f} m mean "
                f"on the training flights"
                + (f", {judged:.3f} m on the held-out ones" if judged is not None else "")
            )
        if tracking is not None:
            held = (
                f"; held out up to {tracking['held_out_max']:.2f}"
                + ("" if tracking["covers_held_out"] else " (not covered)")
                if tracking["held_out_max"] is not None
                else ""
            )
            print(
                f"tracking: the real flights' RMS cross-track error is up to "
                f"{tracking['train_max']:.2f}x their replays' on the training flights{held}: "
                f"the scenario set judges each flight {tracking['scale']:.2f}x as far off its "
                "path as simulated"
            )
            rep = tracking["replay_rmse"]
            side = [
                f"{name} {len(rep[key]['flights'])} flights {rep[key]['mean']:.3f} m mean, "
                f"{rep[key]['max']:.3f} at most, "
                f"{sum(v <= REPLAY_TARGET for v in rep[key]['flights'].values())} within "
                f"{REPLAY_TARGET:g} m"
                for key, name in (("train", "training"), ("held_out", "held out"))
                if rep[key]["flights"]
            ]
            print(f"replays (position RMSE against motion capture): {'; '.join(side)}")
    return 0


def _thrust_range(fit) -> list[float] | None:
    """[lowest, highest] training flight's thrust over the curve, less 1 (``flight_ratios``;
    None from a single flight)."""
    r = np.asarray(fit.flight_ratios, dtype=float)
    return [float(r.min() - 1.0), float(r.max() - 1.0)] if r.size > 1 else None


def _print_levels(span: list[float] | None, veh) -> None:
    """Say how far the flights' own thrust lay from the curve, what the scenario set flies
    of it, and the held-out hover duty's worst error at the logged voltage."""
    if span is None:
        return
    hover = [
        abs(v)
        for v in veh.residuals.get("hover_rel_held_out", {}).values()
        if v is not None and math.isfinite(v)
    ]
    judged = (
        f"; held out, the hover duty at the logged voltage within {max(hover):.1%} of the "
        f"curve's ({len(hover)} flights with hover)"
        if hover
        else ""
    )
    print(
        f"the flights' own thrust: {span[0]:+.1%} to {span[1]:+.1%} of the curve on the "
        "training flights ("
        + ("the curve in their middle; " if veh.freewheel_drop is None else "")
        + f"spread {veh.thrust_spread:.1%}, the scenario set flies "
        f"+-{2 * veh.thrust_spread:.1%}){judged}"
    )


def _spread(rel: float) -> str:
    """The thrust scale's relative spread as printed (none from a single flight)."""
    if not math.isfinite(rel):
        return "one flight: no spread"
    return f"+- {rel:.1%} scale, flight bootstrap"


def _firmware_or_say() -> bool:
    """Whether the firmware bindings the tracking scale's replays need are installed; where
    not, say so (the message names the install) and fit without it."""
    from quadlab.control.firmware import FirmwareMissing, firmware_module

    try:
        firmware_module()
    except FirmwareMissing as exc:
        print(f"quadlab: tracking scale not fitted: {exc}", file=sys.stderr)
        return False
    return True


def _mellinger_hover(veh) -> float | None:
    """The ``ctrlMel.massThrust`` this drone hovers on its setpoint with, counts per N (None
    when it cannot hold its weight on its least battery)."""
    from quadlab.control.errors import ControlError
    from quadlab.control.firmware import mellinger_hover_mass_thrust

    try:
        return mellinger_hover_mass_thrust(veh.params())
    except ControlError:
        return None


def _print_mellinger_advice(mt: float | None) -> None:
    """Say the ``ctrlMel.massThrust`` (``_mellinger_hover``) this drone hovers on its
    setpoint with (the firmware's default leaves a drone weaker than it believes hanging
    low under Mellinger)."""
    if mt is None:
        print("Mellinger: the drone cannot hold its weight at full duty on its least battery")
        return
    print(
        f"Mellinger: set ctrlMel.massThrust to {mt:.0f} on the drone (firmware default 132000) "
        f'and "mellinger_mass_thrust": {mt:.0f} in the vehicle file, or it hangs below its '
        "setpoint (its height integral is capped)"
    )
