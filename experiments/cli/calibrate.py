"""``quadlab calibrate LOGS... --out vehicle.json [--holdout LOGS...] [--mass KG] [--json]``:
fit the vehicle to real flights (``control.calibration``).

Today's fit is the equation-error fit of the steady thrust curve: the firmware's cubic in v
= vbat x duty / 65535, scaled and offset, against the motion-capture vertical acceleration
(``calibration.thrust``). It reports the parameters with their spread, each flight's
residual, and the held-out flights' against the training ones. A log that cannot be used
(no airborne phase, no motion capture) is named and left out; none usable is bad input.
"""

from __future__ import annotations

import argparse
import sys

from quadlab.experiments.results import strict_json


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
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_calibrate)


def _calibrate(args: argparse.Namespace) -> int:
    from quadlab.control.calibration import fit_thrust, to_vehicle_file
    from quadlab.control.calibration.thrust import NANOBENCH_MASS
    from quadlab.control.errors import FlightLogError
    from quadlab.control.flightlogs import read_usable

    train, skipped = read_usable(args.logs)
    test, skipped_test = read_usable(args.holdout)
    for line in skipped + skipped_test:
        print(f"quadlab: left out: {line}", file=sys.stderr)
    if not train:
        raise FlightLogError("no usable flight to fit on (each was left out: see above)")
    fit = fit_thrust(train, NANOBENCH_MASS if args.mass is None else args.mass)
    veh = to_vehicle_file(fit, test)
    veh.write(args.out)
    doc = {
        "out": args.out,
        **veh.as_dict(),
        "scale": fit.scale.tolist(),
        "scale_std": fit.scale_std.tolist(),
        "left_out": skipped + skipped_test,
    }
    if args.json:
        print(strict_json(doc))
    else:
        r = veh.residuals
        c = ", ".join(f"{x:.5f}" for x in veh.thrust_cubic)
        print(
            f"thrust per motor = {c} (c0..c3, N in v = vbat duty / 65535) at mass "
            f"{veh.mass:g} kg: {veh.thrust_ratio:.3f} of the firmware's curve plus "
            f"{fit.scale[1] * fit.mass * 1e3:.1f} mN (+- {fit.scale_std[0] / fit.scale[0]:.1%} "
            f"scale, flight bootstrap); vertical acceleration RMSE {r['train']['mean']:.3f} m/s^2 "
            f"mean on {len(train)} training flights, {r['held_out']['mean']:.3f} mean / "
            f"{r['held_out']['max']:.3f} max on {len(test)} held out -> {args.out}"
        )
    return 0
