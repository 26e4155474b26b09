"""What the cross-validation scripts over flights share (``thrust_offset_cv``,
``replay_cv``): the shared NanoBench folder, the issue's per-flight targets, the distinct
usable flights of a folder and their shuffled folds, the acceleration and hover targets'
shares, and the command line."""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from quadlab.control.errors import ControlError
from quadlab.control.flightlogs import read_usable
from quadlab.control.flightlogs.record import FlightRecord
from quadlab.experiments.results import strict_json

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


def acceleration_targets(az: Sequence[float], hover_rel: Sequence[float]) -> dict[str, Any]:
    """The acceleration and hover targets over held-out flights: ``az`` (m/s^2) each one's
    vertical-acceleration RMSE, ``hover_rel`` its hover duty's error (nan without hover);
    the means, the worst and each target's share of flights that misses it."""
    a = np.asarray(az, dtype=float)
    h = np.abs([x for x in hover_rel if math.isfinite(x)])
    return {
        "held_out": len(a),
        "az_mean": float(a.mean()),
        "az_max": float(a.max()),
        "az_above_target": float(np.mean(a > AZ_TARGET)),
        "with_hover": len(h),
        "hover_max": float(h.max()) if h.size else None,
        "hover_above_target": float(np.mean(h > HOVER_TARGET)) if h.size else None,
    }


def acceleration_text(d: dict[str, Any]) -> str:
    """``acceleration_targets``'s figures as printed."""
    hover = (
        f"; hover {d['hover_above_target']:.1%} above {HOVER_TARGET:.0%} of "
        f"{d['with_hover']} (worst {d['hover_max']:.2%})"
        if d["with_hover"]
        else ""
    )
    return (
        f"az {d['az_above_target']:.1%} of {d['held_out']} above {AZ_TARGET} m/s^2 "
        f"(mean {d['az_mean']:.3f}, worst {d['az_max']:.3f}){hover}"
    )


def command(
    name: str,
    doc: str,
    run: Callable[[str, int, int], dict[str, Any]],
    repeats: int,
    argv: list[str] | None,
) -> dict[str, Any] | None:
    """Parse ``[FOLDER] [--folds 5] [--repeats N] [--json OUT]`` from ``argv`` and return
    ``run(folder, folds, repeats)``, written to OUT as JSON too; None, with one line on
    stderr, where ``run`` refuses the input (a ControlError)."""
    ap = argparse.ArgumentParser(prog=name, description=doc.splitlines()[0])
    ap.add_argument("folder", nargs="?", default=str(NANOBENCH))
    ap.add_argument("--folds", type=int, default=5)
    ap.add_argument("--repeats", type=int, default=repeats)
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    try:
        out = run(args.folder, args.folds, args.repeats)
    except ControlError as exc:  # a bad folder or count, no bindings: one line
        print(f"{name}: {str(exc).splitlines()[0]}", file=sys.stderr)
        return None
    if args.json:
        Path(args.json).write_text(strict_json(out) + "\n", encoding="utf-8")
    return out
