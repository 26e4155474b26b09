"""The phases of a recorded flight from its height: on the ground, take-off, airborne,
landing (``record.PHASES``).

The ground is the median height of the first GROUND_WINDOW s. The flight is airborne from
the first to the last sample of a run more than AIRBORNE_HEIGHT above it (0.30-0.31 m for
NanoBench's flights, whose ground reads 0.05-0.06 m: the acceptance check's window, 0.3 m,
to a sample). Take-off runs from the last sample within LIFT_HEIGHT of the floor before
that, landing to the first such sample after it, the floor being the lowest height on
that side (a landing spot may be higher than the take-off's); the rest is on the ground.
"""

from __future__ import annotations

import numpy as np
from quadlab.control.errors import FlightLogError
from quadlab.control.flightlogs.record import Phase

GROUND_WINDOW = 0.5
"""s at the start of a log whose median height is the ground."""
AIRBORNE_HEIGHT = 0.25
"""m above the ground from which a flight counts as airborne."""
LIFT_HEIGHT = 0.02
"""m above the ground that still counts as on it (take-off starts, landing ends, there)."""
MIN_AIRBORNE = 1.0
"""s: a shorter airborne phase is no flight to replay or fit."""


MERGE_GAP = 0.5
"""s: a dip below the airborne height shorter than this (a motion-capture dropout) never
splits a flight; a longer one does where the drone landed in it."""


def detect_phases(
    t: np.ndarray, z: np.ndarray, source: str, duty: np.ndarray | None = None
) -> tuple[Phase, ...]:
    """The phases of a flight with times t (N,) s and heights z (N,) m (finite), in order.

    A flight runs from the first to the last sample above the airborne height; it is split
    in two only where the drone landed in between: a dip of MERGE_GAP s or more during
    which it came within LIFT_HEIGHT of the ground or its motors (``duty`` (N, 4), where
    the log has it) stopped. Each flight of MIN_AIRBORNE s or more has a take-off, airborne
    and landing phase; a shorter hop counts as ground. FlightLogError naming ``source``
    when there is no flight."""
    t = np.asarray(t, dtype=float)
    z = np.asarray(z, dtype=float)
    if len(t) < 2:
        raise FlightLogError(f"{source}: fewer than 2 samples: no flight")
    early = t <= t[0] + GROUND_WINDOW
    ground = float(np.median(z[early]))
    up = np.flatnonzero(z > ground + AIRBORNE_HEIGHT)
    stopped = np.zeros(len(t), bool) if duty is None else np.all(np.asarray(duty) <= 0, axis=1)
    runs = []
    if len(up):
        start = int(up[0])
        for k in np.flatnonzero(np.diff(t[up]) >= MERGE_GAP):
            i, j = int(up[k]), int(up[k + 1])
            gap = slice(i + 1, j)
            if np.any(z[gap] <= ground + LIFT_HEIGHT) or np.any(stopped[gap]):
                runs.append((start, i))
                start = j
        runs.append((start, int(up[-1])))
        runs = [(a, b) for a, b in runs if t[b] - t[a] >= MIN_AIRBORNE]
    if not runs:
        raise FlightLogError(
            f"{source}: no airborne phase (never {AIRBORNE_HEIGHT:g} m above the ground at "
            f"{ground:.3f} m for {MIN_AIRBORNE:g} s)"
        )
    out = []
    prev = 0
    for n, (a, b) in enumerate(runs):
        nxt = runs[n + 1][0] if n + 1 < len(runs) else len(t)
        # the floor each side: where the drone stood before and where it came down (a
        # landing spot can be higher than the take-off's, e.g. on a box)
        before = np.flatnonzero(z[prev:a] <= z[prev:a].min() + LIFT_HEIGHT)
        lift = prev + int(before[-1]) if len(before) else prev
        rest = z[b:nxt]
        after = np.flatnonzero(rest <= rest.min() + LIFT_HEIGHT)
        down = b + int(after[0]) if len(after) else nxt - 1
        if lift > prev:
            out.append(Phase("ground", float(t[prev]), float(t[lift])))
        out.append(Phase("takeoff", float(t[lift]), float(t[a])))
        out.append(Phase("airborne", float(t[a]), float(t[b])))
        out.append(Phase("landing", float(t[b]), float(t[down])))
        prev = down
    if prev < len(t) - 1:
        out.append(Phase("ground", float(t[prev]), float(t[-1])))
    return tuple(out)
