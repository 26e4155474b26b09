"""Where a recorded flight shows the firmware on its *null setpoint* while airborne.

The null setpoint (``commander.c``, ``crtp_commander_high_level.c``: a zeroed
``setpoint_t``, every mode disabled, thrust 0) means motors off. A drone flown by streamed
setpoints meets it in the air when the client hands back to the high-level commander
(cflib's ``notify_setpoint_stop``, then ``land`` or ``go_to``): streaming stopped the
planner, and a stopped planner gives the null setpoint until its next command. The
controller then outputs zero thrust, the PID reinitialises its integrators (``controllerPid``
on zero thrust; Mellinger and Lee reset theirs likewise), and a drone whose hover needs
its integrators (NanoBench's: PID's 36000 thrust base against a 58-62k hover command) drops
10-50 cm before they refill. Five of the 35 shared NanoBench flights show it, at the end of
their pattern (tests/control/test_null_setpoint.py).

A log sample shows it by any of:

- the logged setpoint: the dataset resamples each signal onto the motion-capture clock by
  interpolation, so a zero setpoint between two others appears as a row that is a blend of
  its neighbours with zero (weights summing to less than BLEND_SUM, to BLEND_TOL);
- the PID's logged command (``controller.cmd_thrust``): while its thrust is not zero the PID
  outputs at least its ``thrustMin`` (PID_THRUST_MIN), so an airborne sample below it was
  interpolated across a zero-thrust tick;
- the PID's logged command falling in one sample by more than RESET_DROP to below
  RESET_LEVEL while the height setpoint does not step down by RESET_SETPOINT_STEP: the PID
  restarted from empty integrators (its 36000 thrust base plus its proportional terms),
  which it does at a null setpoint too short for a resampled sample to show (outside the
  resets the shared PID flights' command changes by a median 11-92 counts a sample and by
  at most 5.4k; a height setpoint stepping down could move its proportional terms faster).
  One shared flight (B5_helix_medium_rep1) shows only this: 52056 -> 36374 at the
  hand-back, and its replay goes from 0.099 to 0.047 m with the estimate error.

Each such sample is held as the null setpoint for its sample period (the log says no more
of its length); ``control.replay`` streams it there.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from quadlab.control.flightlogs.record import Phase

PID_THRUST_MIN = 20000.0
"""The PID's least nonzero collective command (``PID_VEL_THRUST_MIN``,
``platform_defaults_cf2.h``)."""
RESET_DROP = 12000.0
"""Counts the PID's logged command falls by in one sample at a reset (the shared flights'
resets fall 15-55k; no other airborne sample of theirs falls by more than 5.4k)."""
RESET_LEVEL = 42000.0
"""The PID's logged command restarts below this after a reset: its 36000 thrust base plus
its proportional terms (33-37k on the shared flights)."""
RESET_SETPOINT_STEP = 0.05
"""m: a height setpoint stepping down by more than this in the sample may have dropped the
command itself (through the proportional terms): not counted as a reset."""
BLEND_SUM = 0.9
"""A setpoint row whose blend of its neighbours' weights sum to less than this holds a zero
setpoint (a row between its neighbours sums to 1)."""
BLEND_TOL = 0.005
"""m: how closely the blend must reproduce the row."""
MIN_NORM = 0.3
"""m: neighbours closer to the origin than this cannot tell a blend with zero apart."""


def _blend_rows(sp: np.ndarray, air: np.ndarray) -> np.ndarray:
    """(N,) bool: airborne rows of the (N, 3) setpoints that are a blend of their two
    neighbours with zero (the module's docstring)."""
    n = len(sp)
    out = np.zeros(n, bool)
    if n < 3:
        return out
    norm = np.linalg.norm(sp, axis=1)
    near = np.minimum(norm[:-2], norm[2:])
    far = np.maximum(norm[:-2], norm[2:])
    shrunk = air[1:-1] & (near > MIN_NORM) & (norm[1:-1] < BLEND_SUM * far)
    cand = np.nonzero(shrunk)[0] + 1
    for i in cand:
        w, res = _nonnegative_blend(sp[i - 1], sp[i + 1], sp[i])
        if res < BLEND_TOL and w < BLEND_SUM:
            out[i] = True
    return out


def _nonnegative_blend(p: np.ndarray, q: np.ndarray, r: np.ndarray) -> tuple[float, float]:
    """(a + b, |a p + b q - r|) for the a, b >= 0 that bring a p + b q closest to r (3,):
    the unconstrained 2 x 2 solution where it is nonnegative, else the better of the two
    one-sided projections (clipped at 0)."""
    g = np.array([[p @ p, p @ q], [p @ q, q @ q]])
    h = np.array([p @ r, q @ r])
    best = (0.0, float(np.linalg.norm(r)))
    if abs(np.linalg.det(g)) > 1e-12 * g[0, 0] * g[1, 1]:
        a, b = np.linalg.solve(g, h)
        if a >= 0.0 and b >= 0.0:
            return float(a + b), float(np.linalg.norm(a * p + b * q - r))
    for u, hu, guu in ((p, h[0], g[0, 0]), (q, h[1], g[1, 1])):
        c = max(hu / guu, 0.0)
        res = float(np.linalg.norm(c * u - r))
        if res < best[1]:
            best = (float(c), res)
    return best


def _resets(cmd: np.ndarray, setpoint: np.ndarray | None) -> np.ndarray:
    """(N - 1,) bool: whether the PID's command (N,) restarted from empty integrators at
    each sample after the first (the module's docstring)."""
    out = (cmd[:-1] - cmd[1:] > RESET_DROP) & (cmd[1:] < RESET_LEVEL)
    if setpoint is not None:
        z = np.nan_to_num(np.asarray(setpoint, dtype=float)[:, 2])
        out &= z[1:] - z[:-1] >= -RESET_SETPOINT_STEP
    return out


def null_setpoints(
    t: np.ndarray,
    setpoint: np.ndarray | None,
    phases: Sequence[Phase],
    command: np.ndarray | None = None,
    controller: str | None = None,
) -> tuple[tuple[float, float], ...]:
    """The spans (start, end) s on the log's clock, in order, during which the log shows
    the firmware on its null setpoint while airborne.

    Args:
        t: (N,) s, ascending.
        setpoint: (N, 3) m, the logged position setpoint, or None.
        phases: the flight's phases (``phases.detect_phases``): every airborne one is
            searched (none: no spans).
        command: (N,) the PID's logged collective command (0-65535), or None; read only
            when ``controller`` is 'pid' and the signal is live (its airborne median above
            PID_THRUST_MIN: another controller leaves the PID's log at 0): below
            PID_THRUST_MIN, or a reset (RESET_DROP, RESET_LEVEL).
        controller: the flight's controller name, or None.

    Each sample that shows it spans to the next sample (the last: one median sample
    period); adjacent spans merge.
    """
    n = len(t)
    air = np.zeros(n, bool)
    for p in phases:
        if p.name == "airborne":
            air |= (t >= p.start) & (t <= p.end)
    if n < 3 or not air.any():
        return ()
    hit = np.zeros(n, bool)
    if setpoint is not None:
        hit |= _blend_rows(np.asarray(setpoint, dtype=float), air)
    if command is not None and controller == "pid":
        cmd = np.asarray(command, dtype=float)
        if air.any() and np.median(cmd[air]) > PID_THRUST_MIN:
            hit |= air & (cmd < PID_THRUST_MIN)
            hit[1:] |= air[1:] & _resets(cmd, setpoint)
    period = float(np.median(np.diff(t)))
    spans: list[tuple[float, float]] = []
    for i in np.nonzero(hit)[0]:
        start = float(t[i])
        end = float(t[i + 1]) if i + 1 < n else start + period
        if spans and start <= spans[-1][1]:
            spans[-1] = (spans[-1][0], end)
        else:
            spans.append((start, end))
    return tuple(spans)
