"""The issue's four targets judged by cross-validation over flights: what a vehicle
calibrated on some flights makes of flights it has never seen, as the acceptance check's
flights are to a vehicle calibrated on the shared ones.

The distinct flights are shuffled and cut into folds; each fold is held out once and the
vehicle calibrated on the others as ``quadlab calibrate`` does it
(``calibration.calibrate``, thrust and body, no tracking scale: replays do not use it).
Each held-out flight is then replayed (``control.replay``, the defaults) and judged on:

- the replay's position RMSE against motion capture (target: 4 cm on average, 8 cm on
  every flight);
- the simulated RMS tracking error against the real one (target: within 20 %);
- the vertical acceleration through ``thrust_cubic`` and ``mass`` alone (target: RMSE
  0.5 m/s^2) and the hover duty at the logged voltage (target: within 3 %), the acceptance
  check's formulas (``calibration.thrust_residuals``).

    python -m quadlab.experiments.scripts.replay_cv [FOLDER] [--folds 5] [--repeats 1]
        [--json OUT.json]

Printed: each target's share of held-out flights that misses it, the means and the worst,
and the flights that miss the replay target most often. On the 35 distinct shared flights
(five folds, four shuffles, 140 held-out replays, about 55 s): the replays 0.045 m mean
(median 0.030 m), 8.6 % above 8 cm, always the same three flights, the three that ride
their ceiling (the ramp, the PID fast trefoil, B2's fast circle); the tracking error 2.9 %
outside 20 % (the ramp); the acceleration 5.0 % above 0.5 m/s^2, the hover 7.4 % above 3 %
(README.md, "Real flights").

Data: every flight is NanoBench's (Ullah and Baca, arXiv 2603.09908, 2026, the paper's
full title in README.md; BSD 3-Clause, its licence in ``../shared/flight-logs``), read from
``../shared/flight-logs/nanobench`` by default.
"""

from __future__ import annotations

import sys
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
from quadlab.control.calibration import thrust_residuals
from quadlab.control.calibration.calibrate import calibrate
from quadlab.control.replay import replay
from quadlab.experiments.cli.calibrate import REPLAY_TARGET
from quadlab.experiments.scripts import cross_validation as cv

REPLAY_MEAN_TARGET = 0.04
"""m: the issue's replay position RMSE target on average over the flights."""
TRACKING_TARGET = 0.2
"""The issue's bound on the simulated RMS tracking error against the real one (a fraction)."""


def run(folder: str | Path = cv.NANOBENCH, folds: int = 5, repeats: int = 1) -> dict[str, Any]:
    """Cross-validate the calibration over the distinct flights in ``folder`` (``folds``
    folds, ``repeats`` shuffles, seed 0); returns the held-out figures (SI units) and one row
    per held-out flight and shuffle.

    Raises:
        ControlError: ``folds`` not an integer in [2, the number of usable flights],
            ``repeats`` not an integer >= 1, or no flight log in ``folder``.
        FirmwareMissing: without the firmware bindings the replays need.
    """
    recs = cv.flights(folder, folds, repeats)
    rows: list[dict[str, Any]] = []
    for train_i, held in cv.shuffled_folds(len(recs), folds, repeats):
        train = [recs[i] for i in train_i]
        cal = calibrate(train, tracking=False)
        for i in held:
            rec = recs[i]
            m = replay(rec, vehicle=cal.vehicle).metrics
            acc = thrust_residuals(cal.thrust, rec)
            rows.append(
                {
                    "flight": Path(rec.source).name.split(".csv")[0],
                    "position_rmse_m": m["position_rmse_m"],
                    "tracking_rms_real_m": m["tracking_rms_real_m"],
                    "tracking_rms_sim_m": m["tracking_rms_sim_m"],
                    "az_rmse": acc["az_rmse"],
                    "hover_rel": acc["hover_rel"],
                }
            )
    return {"flights": len(recs), "folds": folds, "repeats": repeats, **summary(rows)}


def summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The targets over ``rows`` (``run``'s per-flight rows): each one's share of rows that
    misses it, the means and the worst, the flights that miss the replay target (with how
    often), and the rows themselves."""
    e = np.array([r["position_rmse_m"] for r in rows])
    ratio = np.array([r["tracking_rms_sim_m"] / r["tracking_rms_real_m"] for r in rows])
    missed = Counter(r["flight"] for r in rows if r["position_rmse_m"] > REPLAY_TARGET)
    return {
        **cv.acceleration_targets([r["az_rmse"] for r in rows], [r["hover_rel"] for r in rows]),
        "replay_mean_m": float(e.mean()),
        "replay_median_m": float(np.median(e)),
        "replay_max_m": float(e.max()),
        "replay_above_target": float(np.mean(e > REPLAY_TARGET)),
        "replay_missed": dict(missed.most_common()),
        "tracking_outside_target": float(np.mean(np.abs(ratio - 1.0) > TRACKING_TARGET)),
        "rows": rows,
    }


def main(argv: list[str] | None = None) -> int:
    d = cv.command("replay_cv", __doc__, run, 1, argv)
    if d is None:
        return 2
    print(
        f"{d['flights']} flights, {d['folds']} folds x {d['repeats']} shuffles, "
        f"{d['held_out']} held out:"
    )
    print(
        f"  replay RMSE {d['replay_mean_m']:.3f} m mean (target {REPLAY_MEAN_TARGET}), "
        f"median {d['replay_median_m']:.3f}, worst {d['replay_max_m']:.3f}; "
        f"{d['replay_above_target']:.1%} above {REPLAY_TARGET} m"
        + (
            " (" + ", ".join(f"{k} x{n}" for k, n in d["replay_missed"].items()) + ")"
            if d["replay_missed"]
            else ""
        )
    )
    print(
        f"  simulated tracking error more than {TRACKING_TARGET:.0%} off the real one: "
        f"{d['tracking_outside_target']:.1%}"
    )
    print(f"  {cv.acceleration_text(d)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
