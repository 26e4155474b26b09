"""The thrust offset's cross-validation over flights (``scripts.thrust_offset_cv``).

Data: NanoBench (Ullah and Baca, arXiv 2603.09908, 2026; BSD 3-Clause), read from
../shared/flight-logs (skipped when absent; its licence stays there)."""

from __future__ import annotations

from quadlab.experiments.scripts.thrust_offset_cv import run


def test_the_middle_offset_keeps_more_held_out_flights_within_the_targets(flight_log):
    """Five folds, one shuffle, the 35 distinct shared flights. Measured: the middle leaves 2
    of 35 above 0.5 m/s^2 (worst 0.543) and 2 of 27 above 3 % hover error (worst 3.47 %);
    least squares 4 (0.637) and 5 (4.15 %), with the lower mean RMSE (0.280 against
    0.305 m/s^2, the price of the middle). Bounds: the worst flights 0.58 and 3.8 % against
    at least 0.60 and 4.0 %; the mean within 0.26-0.33 both."""
    folder = flight_log("nanobench/B2_circle_fast_rep1.csv.gz").parent
    doc = run(folder, folds=5, repeats=1)
    mid, lsq = doc["middle"], doc["least-squares"]
    assert doc["flights"] == 35 and mid["held_out"] == lsq["held_out"] == 35
    assert mid["az_max"] <= 0.58 < 0.60 <= lsq["az_max"]
    assert mid["hover_max"] <= 0.038 < 0.040 <= lsq["hover_max"]
    assert mid["az_above_target"] < lsq["az_above_target"]
    assert mid["hover_above_target"] < lsq["hover_above_target"]
    assert 0.26 <= lsq["az_mean"] < mid["az_mean"] <= 0.33
