"""``quadlab log LOG [--json]``: what a flight log holds (``control.flightlogs``)."""

from __future__ import annotations

import argparse

from quadlab.experiments.results import strict_json


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``log`` command."""
    p = sub.add_parser(
        "log",
        help="what a recorded flight holds: format, duration, signals with their rates, "
        "phases, repaired rows (NanoBench CSV or the Crazyflie's micro-SD log)",
    )
    p.add_argument("log", metavar="LOG", help="a NanoBench CSV (plain or .gz) or a usdlog file")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_log)


def _log(args: argparse.Namespace) -> int:
    from quadlab.control.flightlogs import read_log
    from quadlab.control.flightlogs.trim import duty_balance

    rec = read_log(args.log)
    bal = duty_balance(rec)
    doc = {**rec.summary(), "duty_balance": None if bal is None else bal.tolist()}
    if args.json:
        print(strict_json(doc))
        return 0
    t0 = float(rec.t[0])
    print(
        f"{rec.source}: {rec.format}, {rec.duration:.2f} s, {len(rec.t)} rows, controller "
        f"{rec.controller or 'not recorded'}"
    )
    for p in rec.phases:
        print(f"  {p.name:9s} {p.start - t0:7.2f} - {p.end - t0:7.2f} s")
    for a, b in rec.null_setpoints:
        print(
            f"  null      {a - t0:7.2f} - {b - t0:7.2f} s: the firmware's null setpoint in "
            "the air (motors off; replayed as such)"
        )
    if bal is not None:
        each = ", ".join(f"M{i + 1} {k:.3f}" for i, k in enumerate(bal))
        print(
            f"  duty balance at the end of take-off (each motor's duty against the four's "
            f"mean; above 1: a motor making less per duty): {each}"
        )
    for name, s in doc["signals"].items():
        print(f"  {name:32s} {s['rate_hz']:7.1f} Hz {s['samples']:7d} samples")
    for r in doc["repaired_rows"]:
        print(f"  repaired: rows {r['rows'][0]}-{r['rows'][1]} {r['action']}: {r['reason']}")
    return 0
