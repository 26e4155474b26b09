"""The whole calibration chain (``calibration.calibrate``): one order of steps, so the
library, ``quadlab calibrate`` and the example fly the same drone from the same flights.

Data: NanoBench (Ullah and Baca, arXiv 2603.09908, 2026; BSD 3-Clause), read from
../shared/flight-logs (skipped when absent; its licence stays there)."""

from __future__ import annotations

import json

import pytest
from quadlab.control.calibration.calibrate import calibrate
from quadlab.control.errors import FlightLogError
from quadlab.experiments.cli import main


def test_the_library_chain_writes_the_file_the_command_writes(
    split_records, flight_log, tmp_path, capsys
):
    """On the official split (22 training flights, 13 held out) ``calibrate`` without the
    tracking scale gives, key for key, the vehicle file ``quadlab calibrate --no-tracking``
    writes from the same files, the worst motor trim (14.2 % on the training side, +-0.5)
    and the body fit included."""
    from quadlab.control.flightlogs.splits import split

    train, test = split_records
    cal = calibrate(train, test, tracking=False)
    assert cal.body is not None and cal.tracking is None and cal.refined is None
    assert cal.vehicle.motor_trim == pytest.approx(0.142, abs=0.005)
    assert cal.vehicle.motor_time_constant == pytest.approx(cal.body.motor_time_constant)
    cal.vehicle.write(tmp_path / "lib.json")
    files = split(flight_log("nanobench/B8_star_slow_rep1.csv.gz").parent)
    out = tmp_path / "cli.json"
    args = ["calibrate", *map(str, files[0]), "--holdout", *map(str, files[1])]
    assert main([*args, "--out", str(out), "--no-tracking"]) == 0
    capsys.readouterr()
    assert json.loads(out.read_text()) == json.loads((tmp_path / "lib.json").read_text())


def test_the_chain_refuses_no_flights_and_a_bad_offset(split_records):
    with pytest.raises(FlightLogError, match="at least one flight"):
        calibrate([])
    with pytest.raises(FlightLogError, match="thrust offset 'median'"):
        calibrate(split_records[0][:2], offset="median", body=False, tracking=False)
