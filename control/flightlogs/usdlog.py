"""The Crazyflie's own micro-SD card log (the firmware's ``tools/usdlog`` format, versions 1
and 2; the CrazyPAD dataset, Masalimov et al., Data 9(6):79, 2024, MIT, holds real ones).

Layout (little-endian, from the firmware's ``usddeck.c``): the byte 0xBC; uint16 version;
uint16 the number of event types; per type a uint16 id, its NUL-terminated name, a uint16
variable count and each variable as a NUL-terminated ``name(T)`` with T a ``struct`` type
code. Then the records: uint16 event id and a timestamp (version 1: uint32 ms; version 2:
uint64 us), followed by that event's variables packed. Last, a uint32 CRC-32 of everything
before it. The ``fixedFrequency`` event carries the periodic log variables; the others
(Lighthouse, marker events) are events with payloads.

A CRC that does not match, or a last record cut short, is stated as a repair: the records
up to the last complete one are used.
"""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np
from quadlab.control.errors import FlightLogError
from quadlab.control.flightlogs.null_setpoint import null_setpoints
from quadlab.control.flightlogs.phases import detect_phases
from quadlab.control.flightlogs.record import FlightRecord, Repair, SignalInfo
from quadlab.control.flightlogs.repair import bad_rows, plan_repairs

MAGIC = 0xBC
FIXED = "fixedFrequency"


def _name(data: bytes, i: int, source: str) -> tuple[str, int]:
    end = data.find(b"\0", i)
    if end < 0:
        raise FlightLogError(f"{source}: header cut short (no end to a name at byte {i})")
    return data[i:end].decode("utf-8", "replace"), end + 1


def decode_usdlog(path: str | Path) -> tuple[int, dict[str, dict[str, np.ndarray]], list[Repair]]:
    """(version, event name -> {'timestamp' (s), variable -> (N,) values}, repairs)."""
    path = Path(path)
    src = str(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise FlightLogError(f"{src}: cannot read ({exc})") from None
    if len(data) < 9 or data[0] != MAGIC:
        raise FlightLogError(f"{src}: not a Crazyflie micro-SD log (no 0xBC magic byte)")
    version, ntypes = struct.unpack_from("<HH", data, 1)
    if version not in (1, 2):
        raise FlightLogError(f"{src}: usdlog version {version} (expected 1 or 2)")
    i = 5
    types = {}
    for _ in range(ntypes):
        if i + 2 > len(data):
            raise FlightLogError(f"{src}: header cut short")
        (eid,) = struct.unpack_from("<H", data, i)
        name, i = _name(data, i + 2, src)
        (nvar,) = struct.unpack_from("<H", data, i)
        i += 2
        names, fmt = [], "<"
        for _ in range(nvar):
            spec, i = _name(data, i, src)
            if len(spec) < 4 or spec[-3] != "(" or spec[-1] != ")":
                raise FlightLogError(f"{src}: variable {spec!r} of {name} lacks its (T) type")
            names.append(spec[:-3])
            fmt += spec[-2]
        try:
            size = struct.calcsize(fmt)
        except struct.error:
            raise FlightLogError(f"{src}: event {name}: bad type codes {fmt[1:]!r}") from None
        types[eid] = (name, names, struct.Struct(fmt), size)
    repairs: list[Repair] = []
    (crc,) = struct.unpack_from("<I", data, len(data) - 4)
    if zlib.crc32(data[:-4]) != crc:
        repairs.append(Repair((0, 0), "the CRC-32 does not match (damaged or cut off)", "checked"))
    head = struct.Struct("<HI" if version == 1 else "<HQ")
    scale = 1e-3 if version == 1 else 1e-6
    rows: dict[int, list] = {eid: [] for eid in types}
    stamps: dict[int, list] = {eid: [] for eid in types}
    end = len(data) - 4
    count = 0
    while i < end:
        if i + head.size > end:
            break
        eid, ts = head.unpack_from(data, i)
        if eid not in types:
            repairs.append(Repair((count, count), f"unknown event id {eid} at byte {i}", "trimmed"))
            break
        _, _, st, size = types[eid]
        if i + head.size + size > end:
            repairs.append(Repair((count, count), "the last record is cut short", "trimmed"))
            break
        rows[eid].append(st.unpack_from(data, i + head.size))
        stamps[eid].append(ts * scale)
        i += head.size + size
        count += 1
    out: dict[str, dict[str, np.ndarray]] = {}
    for eid, (name, names, _, _) in types.items():
        if not stamps[eid]:
            continue
        vals = np.asarray(rows[eid], dtype=float).reshape(len(stamps[eid]), len(names))
        out[name] = {
            "timestamp": np.asarray(stamps[eid]),
            **{n: vals[:, k] for k, n in enumerate(names)},
        }
    return version, out, repairs


def read_usdlog(path: str | Path) -> FlightRecord:
    """A micro-SD log as a FlightRecord: its ``fixedFrequency`` variables on their clock
    (seconds since boot). Positions are the on-board estimate (``stateEstimate.x/y/z``; the
    log has no motion capture); duty from ``motor.m1..m4``, battery from ``pm.vbatMV`` or
    ``pm.vbat``, setpoints from ``ctrltarget.x/y/z`` and the PID's command from
    ``controller.cmd_thrust`` where logged; the null setpoints from the setpoints alone (the
    log does not say its controller)."""
    path = Path(path)
    version, events, repairs = decode_usdlog(path)
    if FIXED not in events:
        raise FlightLogError(f"{path}: no {FIXED} records (nothing logged periodically)")
    ff = events[FIXED]
    t = ff["timestamp"]

    def block(*names: str) -> np.ndarray | None:
        return np.column_stack([ff[n] for n in names]) if all(n in ff for n in names) else None

    est = block("stateEstimate.x", "stateEstimate.y", "stateEstimate.z")
    if est is None:
        raise FlightLogError(f"{path}: missing variable 'stateEstimate.z' (no height to fly by)")
    vel = block("stateEstimate.vx", "stateEstimate.vy", "stateEstimate.vz")
    duty = block(*(f"motor.m{i}" for i in range(1, 5)))
    sp = block("ctrltarget.x", "ctrltarget.y", "ctrltarget.z")
    vbat = ff["pm.vbatMV"] / 1000.0 if "pm.vbatMV" in ff else ff.get("pm.vbat")
    checked = {k: v for k, v in ff.items() if k != "timestamp"}
    keep, more = plan_repairs(len(t), bad_rows(t, checked, duty, sp, est))
    signals = {}
    for name, ev in events.items():
        for k in ev:
            if k != "timestamp":
                label = k if name == FIXED else f"{name}.{k}"
                signals[label] = SignalInfo.of(ev["timestamp"])
    t, est = t[keep], est[keep]
    sp = None if sp is None else sp[keep]
    phases = detect_phases(t, est[:, 2], str(path), None if duty is None else duty[keep])
    cmd = ff.get("controller.cmd_thrust")
    cmd = None if cmd is None else np.asarray(cmd, dtype=float)[keep]
    return FlightRecord(
        source=str(path),
        format=f"usdlog-v{version}",
        t=t,
        estimate_position=est,
        estimate_velocity=None if vel is None else vel[keep],
        setpoint_position=sp,
        duty=None if duty is None else duty[keep],
        vbat=None if vbat is None else np.asarray(vbat)[keep],
        command_thrust=cmd,
        phases=phases,
        signals=signals,
        repairs=tuple(repairs + more),
        null_setpoints=null_setpoints(t, sp, phases),
        metadata={"events": {k: len(v["timestamp"]) for k, v in events.items()}},
    )
