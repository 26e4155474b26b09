"""Rows of a log that cannot be used, found and cut: duty above the 16-bit maximum,
values that are not finite, setpoints far outside the flown space, time that does not
increase. Each finding is a ``Repair`` stating the rows and what was done, never silent.

A fault that lasts to the end of the log (the two corrupt NanoBench Mellinger files turn
bad at 10 s and 17 s and stay so) trims the log before its first row; shorter runs of bad
rows are dropped alone.
"""

from __future__ import annotations

import numpy as np
from quadlab.control.flightlogs.record import Repair

DUTY_MAX = 65535
SETPOINT_REACH = 5.0
"""m: a setpoint farther than this outside the box the vehicle flew in is corrupt."""


def bad_rows(
    t: np.ndarray,
    columns: dict[str, np.ndarray],
    duty: np.ndarray | None,
    setpoint: np.ndarray | None,
    flown: np.ndarray | None,
) -> list[tuple[np.ndarray, str]]:
    """(mask (N,), reason) for each kind of bad row found (masks of N rows)."""
    n = len(t)
    out: list[tuple[np.ndarray, str]] = []
    nonfinite = np.zeros(n, bool)
    for name, v in columns.items():
        bad = ~np.isfinite(v)
        if bad.ndim > 1:
            bad = bad.any(axis=1)
        if bad.any():
            nonfinite |= bad
            out.append((bad, f"{name} is not finite"))
    back = np.zeros(n, bool)
    back[1:] = ~(np.diff(t) > 0)
    if back.any():
        out.append((back, "time does not increase"))
    if duty is not None:
        over = np.any(duty > DUTY_MAX, axis=1)
        if over.any():
            out.append((over, f"motor duty above {DUTY_MAX}"))
    if setpoint is not None and flown is not None:
        ok = np.all(np.isfinite(flown), axis=1)
        if ok.any():
            lo, hi = flown[ok].min(axis=0), flown[ok].max(axis=0)
            far = np.any(
                (setpoint < lo - SETPOINT_REACH) | (setpoint > hi + SETPOINT_REACH), axis=1
            )
            if far.any():
                out.append(
                    (far, f"setpoint more than {SETPOINT_REACH:g} m outside the flown space")
                )
    return out


def plan_repairs(n: int, findings: list[tuple[np.ndarray, str]]) -> tuple[np.ndarray, list[Repair]]:
    """(keep (N,) bool, repairs): the log is trimmed before the first bad row of a fault
    that lasts to its end (any kind), and shorter runs of bad rows are dropped."""
    keep = np.ones(n, bool)
    repairs: list[Repair] = []
    if not findings:
        return keep, repairs
    anybad = np.zeros(n, bool)
    for mask, _ in findings:
        anybad |= mask
    # the trim point: the first row from which every row to the end is bad
    good = np.flatnonzero(~anybad)
    cut = int(good[-1]) + 1 if len(good) else 0
    # a fault that starts and lasts (bad in most rows after its start) also trims
    for mask, _reason in findings:
        idx = np.flatnonzero(mask)
        if len(idx) and mask[idx[0] :].mean() > 0.9 and idx[0] < cut:
            cut = int(idx[0])
    if cut < n:
        reasons = [r for m, r in findings if m[cut:].any()]
        repairs.append(Repair((cut, n - 1), "; ".join(reasons), "trimmed"))
        keep[cut:] = False
    rest = anybad & keep
    if rest.any():
        idx = np.flatnonzero(rest)
        starts = np.flatnonzero(np.diff(np.concatenate([[-2], idx])) > 1)
        ends = np.concatenate([starts[1:], [len(idx)]]) - 1
        for s, e in zip(starts, ends, strict=True):
            a, b = int(idx[s]), int(idx[e])
            reasons = [r for m, r in findings if m[a : b + 1].any()]
            repairs.append(Repair((a, b), "; ".join(reasons), "dropped"))
        keep &= ~rest
    return keep, repairs
