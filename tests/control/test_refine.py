"""The simulation-error refinement (``control.calibration.refine``): fitted on closed-loop
replays of real flights, it never fits them worse than it started, stays in its bounds,
and its parameters reach the vehicle file, the replay and the scenario set's spreads.

Data: NanoBench (Ullah and Baca, arXiv 2603.09908, 2026; BSD-3-Clause), read from
../shared/flight-logs."""

from __future__ import annotations

import json

import numpy as np
import pytest
from quadlab.control.calibration import read_vehicle, vehicle_from_dict
from quadlab.control.calibration.refine import LOWER, PARAMETERS, UPPER, refine
from quadlab.control.errors import ControlError
from quadlab.control.flightlogs import read_log

WEAK = {"mass": 0.027, "thrust_cubic": [0.02155, 0.02214, -0.00909, 0.00230]}
"""The curve quadlab calibrate fits on the shared flights, rounded."""


def test_the_refinement_fits_the_replays_no_worse_and_the_file_carries_it(
    firmware, flight_log, tmp_path
):
    """Two flights (one PID, one Mellinger), 4 s each, a few evaluations: the stacked
    residuals' sum of squares does not grow (least squares from the default body), the
    parameters stay inside their bounds with finite deviations, and the written file reads
    back with them: the replay's body and the scenario set's motor-lag range follow."""
    from quadlab.control.calibration.refine import START, _Replays

    vf = vehicle_from_dict(WEAK)
    recs = [
        read_log(flight_log("nanobench/pid_B9_trefoil_slow_rep1.csv.gz")),
        read_log(flight_log("nanobench/mellinger_B9_trefoil_slow_rep1.csv.gz")),
    ]
    fit = refine(vf, recs, processes=1, max_evaluations=4, window=4.0)
    assert np.all(fit.values >= LOWER) and np.all(fit.values <= UPPER)
    assert np.all(np.isfinite(fit.std)) and np.all(fit.std > 0)
    stacked = _Replays(vf, recs, None, 4.0)
    cost = {
        k: float(np.sum(stacked(x) ** 2)) for k, x in (("before", START), ("after", fit.values))
    }
    assert cost["after"] <= cost["before"] * (1 + 1e-9), cost
    path = tmp_path / "v.json"
    fit.apply(vf).write(path)
    back = read_vehicle(path)
    for name, value in zip(PARAMETERS, fit.values, strict=True):
        assert getattr(back, name) == pytest.approx(value, rel=1e-12)
    body = back.body()
    assert body.motor_time_constant == pytest.approx(fit.values[0])
    assert body.inertia[0] == pytest.approx(1.43e-5 * fit.values[1])
    lo, hi = back.scenario_spreads()["motor_time_constant"]
    assert lo <= fit.values[0] <= hi and hi - lo >= 0.01 - 1e-12
    assert json.loads(path.read_text())["residuals"]["replay"]["window_s"] == 4.0


@pytest.mark.parametrize(
    ("change", "words"),
    [
        ({"motor_time_constant": -0.01}, "motor_time_constant: expected a number in"),
        ({"inertia_scale": 20.0}, "inertia_scale: expected a number in"),
        ({"refined_std": {"lag": 0.1}}, "refined_std: expected an object with keys"),
        ({"refined_std": {"inertia_scale": "x"}}, r"refined_std\.inertia_scale"),
        ({"estimate_error": [0.02, 0.02]}, "estimate_error: expected a list of 3 numbers"),
        ({"estimate_error": [0.02, 0.02, 1.5]}, r"estimate_error: expected 3 numbers in \[0, 1\)"),
        ({"estimate_error_time": 0}, r"estimate_error_time: expected a number in \(0, 60\]"),
        ({"tracking_scale": 0.8}, r"v.json: tracking_scale: expected a number in \[1, 5\]"),
        ({"tracking_scale": "x"}, r"v.json: tracking_scale: expected finite numbers"),
    ],
)
def test_bad_refined_values_are_named(change, words):
    with pytest.raises(ControlError, match=words):
        vehicle_from_dict({**WEAK, **change}, "v.json")


def test_the_refinement_without_the_firmware_says_how_to_install_it(
    no_firmware, flight_log, tmp_path, capsys
):
    """``quadlab calibrate --refine`` on a machine without cffirmware: exit 2, one line
    naming the install, no vehicle file written."""
    from quadlab.experiments.cli.main import main

    log = flight_log("nanobench/pid_B9_trefoil_slow_rep1.csv.gz")
    out = tmp_path / "v.json"
    assert main(["calibrate", str(log), "--out", str(out), "--refine"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "pip install ../shared/crazyflie-firmware/" in err
    assert not out.exists()
