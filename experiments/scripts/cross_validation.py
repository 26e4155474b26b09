"""What the cross-validation scripts over flights share (``thrust_offset_cv``,
``replay_cv``): the shared NanoBench folder, the issue's per-flight targets, the distinct
usable flights of a folder and their shuffled folds."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
from quadlab.control.errors import ControlError
from quadlab.control.flightlogs import read_usable
from quadlab.control.flightlogs.record import FlightRecord

NANOBENCH = Path(__file__).resolve().parents[2].parent / "shared" / "flight-logs" / "nanobench"
AZ_TARGET = 0.5
"""m/s^2: the issue's vertical-acceleration RMSE target per flight."""
HOVER_TARGET = 0.03
"""The issue's hover-duty target per flight (a fraction)."""


def flights(folder: str | Path, folds: int, repeats: int) -> list[FlightRecord]:
    """The distinct usable flights in ``folder`` (``flightlogs.read_usable``: a repeated
    recording once, the ones that never flew left out), checked against ``folds`` and
    ``repeats``.

    Raises:
        ControlError: ``folds`` not an integer in [2, the number of usable flights],
            ``repeats`` not an integer >= 1, or no flight log in ``folder``.
    """
    if not (isinstance(repeats, int) and repeats >= 1):
        raise ControlError(f"repeats {repeats!r}: expected an integer >= 1")
    if not (isinstance(folds, int) and folds >= 2):
        raise ControlError(f"folds {folds!r}: expected an integer >= 2")
    folder = Path(folder)
    files = sorted(folder.glob("*.csv*")) if folder.is_dir() else []
    if not files:
        raise ControlError(f"{folder}: no flight log (*.csv, *.csv.gz) there")
    recs, _ = read_usable(files)
    if folds > len(recs):
        raise ControlError(f"folds {folds}: more than the {len(recs)} usable flights")
    return recs


def shuffled_folds(n: int, folds: int, repeats: int) -> Iterator[tuple[list[int], list[int]]]:
    """(training, held-out) indices into ``n`` flights: ``repeats`` shuffles (seed 0), each
    cut into ``folds`` folds held out once in turn."""
    rng = np.random.default_rng(0)
    for _ in range(repeats):
        order = rng.permutation(n)
        for held in np.array_split(order, folds):
            yield [int(i) for i in order if i not in held], [int(i) for i in held]
