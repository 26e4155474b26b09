"""The thrust fit's offset judged by cross-validation over flights: the middle of the flights'
own levels against the samples' least squares (``calibration.thrust.fit_thrust(offset=...)``).

The flights are shuffled and cut into folds; each fold is held out once and the curve
fitted on the others, both ways. Each held-out flight is judged by the acceptance check's
formulas through ``thrust_cubic`` and ``mass`` alone (``calibration.thrust_residuals``): its
vertical-acceleration RMSE and its hover duty's error at the logged voltage. Printed per
offset: how many held-out flights are above 0.5 m/s^2 and above 3 %, the worst and the mean.

    python -m quadlab.experiments.scripts.thrust_offset_cv [FOLDER] [--folds 5]
        [--repeats 4] [--json OUT.json]

On the 35 distinct shared flights (five folds, four shuffles, 140 held-out flights, about
45 s): the middle leaves 5.0 % of them above 0.5 m/s^2 (the worst 0.54) and 7.4 % of the
108 with hover above 3 % (the worst 3.5 %), least squares 11.4 % (0.65) and 20.4 %
(4.3 %); the mean RMSE is 0.305 against 0.282 m/s^2.

Data: NanoBench (Ullah and Baca, "NanoBench: A Multi-Task Benchmark Dataset for
Nano-Quadrotor System Identification, Control, and State Estimation", arXiv 2603.09908,
2026; BSD 3-Clause), read from ``../shared/flight-logs/nanobench`` by default.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
from quadlab.control.calibration import fit_thrust
from quadlab.control.calibration.thrust import OFFSETS, thrust_residuals
from quadlab.control.errors import ControlError
from quadlab.experiments.results import strict_json
from quadlab.experiments.scripts.cross_validation import (
    AZ_TARGET,
    HOVER_TARGET,
    NANOBENCH,
    flights,
    shuffled_folds,
)


def run(folder: str | Path = NANOBENCH, folds: int = 5, repeats: int = 4) -> dict[str, Any]:
    """Cross-validate both offsets over the distinct flights in ``folder`` (``folds`` folds,
    ``repeats`` shuffles, seed 0); returns each offset's held-out figures.

    Raises:
        ControlError: ``folds`` not an integer in [2, the number of usable flights],
            ``repeats`` not an integer >= 1, or no flight log in ``folder``.
    """
    recs = flights(folder, folds, repeats)
    judged: dict[str, list[tuple[float, float]]] = {o: [] for o in OFFSETS}
    for train_i, held in shuffled_folds(len(recs), folds, repeats):
        train = [recs[i] for i in train_i]
        for offset in OFFSETS:
            fit = fit_thrust(train, offset=offset)
            for i in held:
                r = thrust_residuals(fit, recs[i])
                judged[offset].append((r["az_rmse"], r["hover_rel"]))
    out: dict[str, Any] = {"flights": len(recs), "folds": folds, "repeats": repeats}
    for offset, rows in judged.items():
        az = np.array([a for a, _ in rows])
        hover = np.abs([h for _, h in rows if math.isfinite(h)])
        out[offset] = {
            "held_out": len(az),
            "az_mean": float(az.mean()),
            "az_max": float(az.max()),
            "az_above_target": float(np.mean(az > AZ_TARGET)),
            "with_hover": len(hover),
            "hover_max": float(hover.max()) if hover.size else None,
            "hover_above_target": float(np.mean(hover > HOVER_TARGET)) if hover.size else None,
        }
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", nargs="?", default=str(NANOBENCH))
    ap.add_argument("--folds", type=int, default=5)
    ap.add_argument("--repeats", type=int, default=4)
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    try:
        doc = run(args.folder, args.folds, args.repeats)
    except ControlError as exc:  # a bad folder or count: one line, exit 2
        print(f"thrust_offset_cv: {str(exc).splitlines()[0]}", file=sys.stderr)
        return 2
    print(f"{doc['flights']} flights, {doc['folds']} folds x {doc['repeats']} shuffles:")
    for offset in OFFSETS:
        d = doc[offset]
        hover = (
            f"; hover {d['hover_above_target']:.1%} above {HOVER_TARGET:.0%} of "
            f"{d['with_hover']} (worst {d['hover_max']:.2%})"
            if d["with_hover"]
            else ""
        )
        print(
            f"  {offset:14s} az {d['az_above_target']:.1%} of {d['held_out']} above "
            f"{AZ_TARGET} m/s^2 (mean {d['az_mean']:.3f}, worst {d['az_max']:.3f}){hover}"
        )
    if args.json:
        Path(args.json).write_text(strict_json(doc) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
