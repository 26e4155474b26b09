"""A drone weaker than the firmware believes, in the lab's onboard Mellinger loop: with the
firmware's default ``ctrlMel.massThrust`` it hangs below its setpoint and no trajectory is
certified for it; with the value ``mellinger_hover_mass_thrust`` gives (and ``quadlab
calibrate`` prints), set in its vehicle file, the same drone is flight-ready there."""

from __future__ import annotations

import json

import pytest
from quadlab.experiments.cli import main

WEAK = {"mass": 0.027, "thrust_cubic": [0.02155, 0.02214, -0.00909, 0.00230]}
"""The curve quadlab calibrate fits on the shared NanoBench flights, rounded."""


@pytest.mark.slow
def test_the_tuned_mellinger_makes_the_weak_drone_flight_ready(
    firmware, shared_map, tmp_path, capsys
):
    """maze_2022_1's lab leg on 3.9 V, certified across the direct and onboard Mellinger
    loops: refused at the default (the Mellinger flights never come within the goal's
    10 cm), flight-ready with massThrust 220155 (measured 2.35 s, worst flight 0.32 m from
    the obstacles for the 0.25 m margin)."""
    from quadlab.control.calibration import read_vehicle
    from quadlab.control.firmware import mellinger_hover_mass_thrust

    plain, tuned = tmp_path / "plain.json", tmp_path / "tuned.json"
    plain.write_text(json.dumps(WEAK))
    mt = mellinger_hover_mass_thrust(read_vehicle(plain).params(3.9))
    tuned.write_text(json.dumps({**WEAK, "mellinger_mass_thrust": mt}))
    args = ["trajectory", str(shared_map("maze_2022_1.json")), "--kind", "min-snap"]
    args += ["--optimize-time", "--trackable-by", "report,onboard:mellinger", "--battery", "3.9"]
    args += ["--csv", str(tmp_path / "t.csv"), "--json"]
    assert main([*args, "--vehicle", str(plain)]) == 1
    err = capsys.readouterr().err
    assert "onboard:mellinger" in err and "timed_out" in err, err
    assert main([*args, "--vehicle", str(tuned)]) == 0
    doc = json.loads(capsys.readouterr().out)
    cert = doc["certificate"]
    assert cert["flight_ready"] and cert["worst"]["min_clearance"] >= 0.25
    assert doc["duration"] <= 2.6
