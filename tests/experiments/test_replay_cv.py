"""The issue's four targets judged by cross-validation over flights
(``scripts.replay_cv``).

Data: NanoBench (Ullah and Baca, arXiv 2603.09908, 2026; BSD 3-Clause), read from
../shared/flight-logs (skipped when absent; its licence stays there)."""

from __future__ import annotations

import math

import pytest
from quadlab.experiments.scripts.replay_cv import REPLAY_TARGET, run, summary


def _row(flight: str, e: float, real: float, sim: float, az: float, hover: float) -> dict:
    return {
        "flight": flight,
        "position_rmse_m": e,
        "tracking_rms_real_m": real,
        "tracking_rms_sim_m": sim,
        "az_rmse": az,
        "hover_rel": hover,
    }


def test_the_summary_counts_each_target_on_its_own_rows():
    """Four rows, one missing each target (a replay 9 cm off, a simulated tracking 25 % too
    good, 0.6 m/s^2, -3.5 % hover) and one without hover: each share is 1/4 (hover 1/3),
    the miss named once."""
    rows = [
        _row("a", 0.09, 0.3, 0.3, 0.2, 0.01),
        _row("b", 0.02, 0.4, 0.3, 0.2, 0.0),
        _row("c", 0.03, 0.3, 0.33, 0.6, math.nan),
        _row("d", 0.02, 0.3, 0.3, 0.2, -0.035),
    ]
    d = summary(rows)
    assert d["held_out"] == 4 and d["replay_mean_m"] == pytest.approx(0.04)
    assert d["replay_above_target"] == d["tracking_outside_target"] == 0.25
    assert d["az_above_target"] == 0.25 and d["az_max"] == 0.6
    assert d["with_hover"] == 3 and d["hover_above_target"] == pytest.approx(1 / 3)
    assert d["hover_max"] == pytest.approx(0.035) and d["replay_missed"] == {"a": 1}


@pytest.mark.slow
def test_unseen_flights_miss_the_replay_target_only_at_their_ceiling(firmware, flight_log):
    """Five folds, one shuffle, the 35 distinct shared flights, each replayed on a vehicle
    calibrated on the other 28 (thrust and body). Measured: replays 0.045 m mean (median
    0.030), 3 of 35 above 8 cm, and they are the three that ride their ceiling (the ramp at
    full duty, 0.33 m; the PID fast trefoil at the PID's thrust cap; B2's fast circle at it
    after the PID's reset); the simulated tracking error more than 20 % off the real one on
    the ramp alone; vertical acceleration above 0.5 m/s^2 on 2 (worst 0.543), hover above
    3 % on 2 of 27 (worst 3.47 %). Bounds: the mean 0.040-0.050 m, the misses exactly those
    three, at most 2 tracking misses, the worst acceleration 0.58 and hover 3.8 %."""
    folder = flight_log("nanobench/B2_circle_fast_rep1.csv.gz").parent
    d = run(folder, folds=5, repeats=1)
    assert d["flights"] == d["held_out"] == 35
    assert 0.040 <= d["replay_mean_m"] <= 0.050 and d["replay_median_m"] <= 0.035
    assert set(d["replay_missed"]) == {
        "B6_linear_ramp_rep2",
        "pid_B9_trefoil_fast_rep2",
        "B2_circle_fast_rep1",
    }
    assert d["replay_max_m"] > REPLAY_TARGET
    assert d["tracking_outside_target"] <= 2 / 35
    assert d["az_max"] <= 0.58 and d["hover_max"] <= 0.038
