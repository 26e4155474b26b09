"""``read_log``: any flight log quadlab reads, told by its content."""

from __future__ import annotations

from pathlib import Path

from quadlab.control.errors import FlightLogError
from quadlab.control.flightlogs.nanobench import read_nanobench, repeats
from quadlab.control.flightlogs.record import FlightRecord
from quadlab.control.flightlogs.usdlog import MAGIC, read_usdlog


def read_log(path: str | Path) -> FlightRecord:
    """A NanoBench CSV (plain or gzip) or a Crazyflie micro-SD log, as a FlightRecord."""
    path = Path(path)
    try:
        with open(path, "rb") as f:
            first = f.read(2)
    except OSError as exc:
        raise FlightLogError(f"{path}: cannot read ({exc})") from None
    if first[:1] == bytes([MAGIC]):
        return read_usdlog(path)
    if first == b"\x1f\x8b" or first[:1] == b"t":
        return read_nanobench(path)
    raise FlightLogError(
        f"{path}: neither a NanoBench CSV (header 't,px,py,pz,...', plain or gzip) nor a "
        "Crazyflie micro-SD log (first byte 0xBC)"
    )


def read_usable(
    paths: list[str | Path],
    needs: tuple[str, ...] = ("position", "duty", "vbat"),
    besides: list[str | Path] = (),
) -> tuple[list[FlightRecord], list[str]]:
    """(records, left out): the flights of ``paths`` that hold the signals ``needs``
    (FlightRecord field names), and for each other one why it was left out (it never flew,
    lacks a signal, or repeats a flight: a second file of one NanoBench recording, or one
    that ``besides`` already holds; ``nanobench.repeats``). A path that does not exist, or
    is not a flight log, still raises."""
    out: list[FlightRecord] = []
    skipped: list[str] = []
    for p in paths:
        if not Path(p).is_file():
            raise FlightLogError(f"{p}: no such file")
    repeated = repeats(list(paths), list(besides))
    for p in paths:
        if str(p) in repeated:
            skipped.append(repeated[str(p)])
            continue
        try:
            rec = read_log(p)
        except FlightLogError as exc:
            if "no airborne phase" not in str(exc):
                raise
            skipped.append(str(exc))
            continue
        lacking = [n for n in needs if getattr(rec, n) is None]
        if lacking:
            skipped.append(f"{p}: no {lacking[0]} (needed: {', '.join(needs)})")
        else:
            out.append(rec)
    return out, skipped
