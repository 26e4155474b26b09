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

import sys
from pathlib import Path
from typing import Any

from quadlab.control.calibration import fit_thrust
from quadlab.control.calibration.thrust import OFFSETS, thrust_residuals
from quadlab.experiments.scripts.cross_validation import (
    NANOBENCH,
    acceleration_targets,
    acceleration_text,
    command,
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
        out[offset] = acceleration_targets([a for a, _ in rows], [h for _, h in rows])
    return out


def main(argv: list[str] | None = None) -> int:
    doc = command("thrust_offset_cv", __doc__, run, 4, argv)
    if doc is None:
        return 2
    print(f"{doc['flights']} flights, {doc['folds']} folds x {doc['repeats']} shuffles:")
    for offset in OFFSETS:
        print(f"  {offset:14s} {acceleration_text(doc[offset])}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
