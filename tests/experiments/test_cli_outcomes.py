"""What the command line answers: exit 1 for a well-formed request without a safe answer
and 2 for bad input, on every command; a certificate that travels with its files; compare's
summary per trajectory kind."""

from __future__ import annotations

import json

import pytest
from quadlab.experiments.cli import main
from quadlab.trajopt.trajectory_files import read_record, read_trajectory, record_path

SMALL_SET = {"samples": 0, "rates": [500.0], "motor_time_constant": [0.05, 0.05]}
"""A small scenario set (nominal and the mass and thrust ends per setup) to keep flights
few; its setups are named per test."""


def _one_line(err: str, start: str) -> None:
    assert err.startswith(start), err
    assert err.count("\n") == 1, err


@pytest.mark.parametrize(
    ("args", "start"),
    [
        (["maps", "check", "NOPE.json"], "quadlab: error:"),
        (["plan", "lab_maze_1", "--margin", "-1"], "quadlab: error:"),
        (["trajectory", "lab_maze_1", "--speed", "0", "--csv", "T"], "quadlab: error:"),
        (["fly", "lab_maze_1", "--trajectory", "NOPE.csv"], "quadlab: error:"),
        (["certify", "lab_maze_1", "--trajectory", "NOPE.csv"], "quadlab: error:"),
        (["export", "lab_maze_1", "--trajectory", "NOPE.csv", "--out", "O"], "quadlab: error:"),
        (["compare", "NOPE", "--out", "O"], "quadlab: error:"),
        (["sweep", "NOPE.json", "--out", "O"], "quadlab: error:"),
        (["fly", "lab_maze_1", "--relative"], "quadlab: error: --relative applies to a"),
    ],
)
def test_bad_input_exits_2_in_one_line_on_every_command(args, start, tmp_path, capsys):
    args = [str(tmp_path / a) if a in ("T", "O") else a for a in args]
    assert main(args) == 2
    _one_line(capsys.readouterr().err, start)


def test_no_path_exits_1(tmp_path, capsys):
    world = {
        "bounds": {"extents": [0, 4, 0, 2, 0, 2]},
        "blocks": [{"extents": [1.9, 2.1, 0, 2, 0, 2]}],  # a wall across the room
        "start": [0.5, 1.0, 1.0],
        "goal": [3.5, 1.0, 1.0],
    }
    (tmp_path / "walled.json").write_text(json.dumps(world))
    for cmd in (["plan"], ["trajectory", "--csv", str(tmp_path / "t.csv")], ["fly"]):
        assert main([cmd[0], str(tmp_path / "walled.json"), *cmd[1:]]) == 1
        _one_line(capsys.readouterr().err, "quadlab: no path:")


def test_an_unsafe_crazyflie_file_is_refused_with_exit_1(shared_map, tmp_path, capsys):
    """The issue's case: plain min snap through maze_2022_1's shortcut waypoints comes within
    0.225 m of a block; the refusal is right, and it is no bad input."""
    args = ["trajectory", str(shared_map("maze_2022_1.json")), "--kind", "min-snap"]
    args += ["--csv", str(tmp_path / "t.csv"), "--crazyflie", str(tmp_path / "cf.csv")]
    assert main(args) == 1
    err = capsys.readouterr().err
    _one_line(err, "quadlab: refused: the Crazyflie pieces come within 0.22")
    assert not (tmp_path / "cf.csv").exists()
    # without the Crazyflie file the CSV is written to look at, and the answer is still "no"
    assert main(args[:-2]) == 1
    assert "not safe to fly: exit 1" in capsys.readouterr().out
    assert read_trajectory(tmp_path / "t.csv").duration > 0


def test_certify_flies_every_loop_it_can_and_names_the_onboard_refusal(firmware, tmp_path, capsys):
    """The issue's case, on lab_maze_3 (a constant-velocity polyline of 59 pieces that no 31
    smooth pieces follow within 1 cm): the file is well formed, so the direct loop flies
    every scenario, the onboard ones fail as not-uploadable with the fit's reason, and the
    verdict is exit 1 with the table, as for any other 'not flight-ready'."""
    csv = tmp_path / "cv.csv"
    assert main(["trajectory", "lab_maze_3", "--csv", str(csv)]) == 0
    capsys.readouterr()
    (tmp_path / "set.json").write_text(
        json.dumps({**SMALL_SET, "setups": ["report", "onboard:mellinger"]})
    )
    args = ["certify", "lab_maze_3", "--trajectory", str(csv), "--scenarios"]
    assert main([*args, str(tmp_path / "set.json"), "--json"]) == 1
    doc = json.loads(capsys.readouterr().out)
    onboard = [r for r in doc["rows"] if r["scenario"].startswith("onboard:mellinger")]
    direct = [r for r in doc["rows"] if r["scenario"].startswith("report")]
    assert len(onboard) == len(direct) == 6  # nominal, mass and thrust ends, one motor lag
    assert all(r["status"] == "not-uploadable" and not r["keeps_margin"] for r in onboard)
    assert all("no 31 degree-7 pieces stay within 0.01 m" in r["reason"] for r in onboard)
    assert all(r["status"] == "completed" and r["min_clearance"] > 0.2 for r in direct)
    assert not doc["flight_ready"] and doc["worst"]["status"] == "not-uploadable"
    # the text table says the same, with the reason on the row
    assert main([*args, str(tmp_path / "set.json")]) == 1
    out = capsys.readouterr().out
    assert "FAIL not-uploadable" in out and "cannot be uploaded: no 31" in out
    assert "NOT flight-ready over 12 scenarios of report, onboard:mellinger" in out


@pytest.mark.slow
def test_a_flight_ready_file_records_its_certificate_and_is_read_by_it(firmware, tmp_path, capsys):
    """trajectory --optimize-time writes the certificate into the CSV's record line and
    beside the Crazyflie file; fly warns in one line outside the recorded set (and not
    inside it); certify --trajectory takes the recorded set by default, --trackable-by
    names another."""
    csv, cf = tmp_path / "t.csv", tmp_path / "cf.csv"
    args = ["trajectory", "lab_maze_1", "--kind", "min-snap", "--optimize-time"]
    args += ["--trackable-by", "report", "--csv", str(csv), "--crazyflie", str(cf), "--json"]
    assert main(args) == 0
    summary = json.loads(capsys.readouterr().out)
    for rec in (read_record(csv), read_record(cf)):
        c = rec["certificate"]
        assert rec["kind"] == "min-snap-flight-ready" and c["flight_ready"]
        assert c["setups"] == ["report"] and c["margin"] == 0.25
        assert c["vehicle"]["name"] == "crazyflie2" and c["vehicle"]["mass"] == pytest.approx(0.03)
        assert c["worst"]["scenario"] == summary["worst_scenario"]
        assert c["worst"]["min_clearance"] == pytest.approx(summary["worst_clearance"])
        assert c["scenarios"] == summary["scenarios"] and c["quadlab"]
    assert record_path(cf).name == "cf.quadlab.json" and record_path(cf).is_file()
    # flown outside the set: one warning line (stderr), the flight itself as always
    assert main(["fly", "lab_maze_1", "--trajectory", str(cf), "--loop", "onboard", "--json"]) == 0
    err = capsys.readouterr().err
    _one_line(err, f"quadlab: warning: {cf} was certified for report at 0.25 m, not for onboard")
    assert main(["fly", "lab_maze_1", "--trajectory", str(csv), "--json"]) == 0
    assert capsys.readouterr().err == ""
    # certify reads the recorded set (the report controller's 12 scenarios) by default
    assert main(["certify", "lab_maze_1", "--trajectory", str(csv), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["setups"] == ["report"] and doc["scenarios"] == 12
    assert doc["set_from"] == "the set the file records"


def test_a_record_that_is_not_json_is_named(tmp_path):
    from quadlab.trajopt import ExportError
    from quadlab.trajopt.trajectory_files import CSV_HEADER

    f = tmp_path / "t.csv"
    f.write_text("# quadlab: {not json\n" + CSV_HEADER + "\n" + ",".join(["0"] * 18) + "\n")
    with pytest.raises(ExportError, match=r"t\.csv: the quadlab record is not JSON"):
        read_record(f)


def test_compare_says_per_kind_which_failures_are_expected(shared_map, tmp_path, capsys):
    """Plain min snap cuts maze_2022_1's corners; the summary line counts per kind and says
    that kind is a naive baseline, and the flight-ready rows name the set they are
    certified for (column and row field)."""
    out = tmp_path / "cmp"
    args = ["compare", str(shared_map("maze_2022_1.json")), "--out", str(out)]
    args += ["--planners", "astar", "--no-progress"]
    args += ["--no-topp", "--kinds", "constant-velocity", "min-snap", "min-snap-flight-ready"]
    assert main(args) == 0
    text = capsys.readouterr().out
    line = next(x for x in text.splitlines() if "combinations succeeded" in x)
    assert line.startswith("2/3 combinations succeeded: constant-velocity 1/1")
    assert "min-snap 0/1 (a naive baseline" in line and "failures are expected" in line
    assert "min-snap-flight-ready 1/1 (certified for report only" in line
    rows = json.loads((out / "results.json").read_text())
    by = {r["trajectory"]: r for r in rows}
    assert by["min-snap-flight-ready"]["certified_for"] == "report"
    assert by["constant-velocity"]["certified_for"] is None
    assert "certified for" in text.splitlines()[0]


WEAK_VEHICLE = {"mass": 0.027, "thrust_cubic": [0.02155, 0.02214, -0.00909, 0.00230]}
"""The curve quadlab calibrate fits on the shared NanoBench flights (rounded), 27 g."""


@pytest.mark.parametrize(
    "cmd",
    [
        ["fly", "lab_maze_1"],
        ["trajectory", "lab_maze_1", "--csv", "T"],
        ["certify", "lab_maze_1"],
        ["export", "lab_maze_1", "--kind", "min-snap", "--out", "O"],
        ["compare", "lab_maze_1", "--out", "O"],
    ],
)
@pytest.mark.parametrize(
    ("doc", "words"),
    [
        ({**WEAK_VEHICLE, "mas": 0.03}, "unknown key 'mas'"),
        ({**WEAK_VEHICLE, "mass": -0.03}, "mass: expected a number > 0 kg"),
        ({**WEAK_VEHICLE, "thrust_cubic": [0.1, -0.05, 0.0, 0.0]}, "the thrust falls with duty"),
        ({**WEAK_VEHICLE, "max_speed": 0.0}, "max_speed: expected a speed in (0, 50] m/s"),
    ],
)
def test_a_bad_vehicle_file_exits_2_naming_the_key(cmd, doc, words, tmp_path, capsys):
    (tmp_path / "v.json").write_text(json.dumps(doc))
    args = [str(tmp_path / a) if a in ("T", "O") else a for a in cmd]
    assert main([*args, "--vehicle", str(tmp_path / "v.json")]) == 2
    err = capsys.readouterr().err
    _one_line(err, f"quadlab: error: {tmp_path / 'v.json'}: ")
    assert words in err


def test_a_battery_out_of_range_exits_2(capsys):
    assert main(["fly", "lab_maze_1", "--battery", "1.5"]) == 2
    _one_line(capsys.readouterr().err, "quadlab: error: --battery 1.5: ")


def test_a_drone_too_weak_for_the_thrust_rule_exits_1(tmp_path, capsys):
    """At its flights' least battery (3.04 V) the calibrated drone makes 1.05 g: 80 % of it
    cannot hold its weight, a request without a safe answer."""
    doc = {**WEAK_VEHICLE, "battery_range": [3.04, 3.9]}
    (tmp_path / "weak.json").write_text(json.dumps(doc))
    args = ["trajectory", "lab_maze_1", "--kind", "min-snap", "--optimize-time"]
    args += ["--vehicle", str(tmp_path / "weak.json"), "--csv", str(tmp_path / "t.csv")]
    assert main(args) == 1
    err = capsys.readouterr().err
    _one_line(err, "quadlab: not flight-ready: vehicle weak makes 10.")
    assert "(1.05 g) at its rotors' full thrust" in err


def test_fly_and_certify_with_a_calibrated_vehicle(tmp_path, capsys):
    """--vehicle flies the calibrated drone (its battery reported) and certify takes the
    set's thrust spread from the calibration (twice its thrust_spread)."""
    doc = {**WEAK_VEHICLE, "battery_range": [3.04, 3.9], "thrust_spread": 0.02}
    (tmp_path / "cal.json").write_text(json.dumps(doc))
    veh = ["--vehicle", str(tmp_path / "cal.json"), "--battery", "3.9"]
    assert main(["fly", "lab_maze_1", *veh, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["battery"] == 3.9 and out["success"]
    assert main(["trajectory", "lab_maze_1", "--csv", str(tmp_path / "t.csv")]) == 0
    capsys.readouterr()
    args = ["certify", "lab_maze_1", "--trajectory", str(tmp_path / "t.csv"), *veh]
    main([*args, "--trackable-by", "report", "--json"])  # the verdict aside: the set it flew
    doc = json.loads(capsys.readouterr().out)
    assert doc["battery"] == 3.9 and doc["spreads_from_vehicle"] == ["thrust_error"]
    thrusts = {r["scenario"] for r in doc["rows"] if "thrust" in r["scenario"]}
    assert any("thrust +4.0%" in s for s in thrusts), thrusts


def test_a_trajectory_faster_than_the_calibration_flew_says_so(tmp_path, capsys):
    """A calibrated vehicle's ``max_speed`` (the fastest its flights flew) travels into the
    trajectory's summary: the peak speed over it, and the text says the model is
    extrapolated past it (the shared flights reach 1.92 m/s; lab_maze_1's trajectory peaks
    at 3.7 m/s); certify says it of a trajectory file judged for the drone. Without the key
    the vehicle has no such range."""
    doc = {**WEAK_VEHICLE, "battery_range": [3.04, 3.9], "max_speed": 1.5}
    (tmp_path / "cal.json").write_text(json.dumps(doc))
    args = ["trajectory", "lab_maze_1", "--kind", "min-snap", "--optimize-time"]
    args += ["--trackable-by", "report", "--vehicle", str(tmp_path / "cal.json")]
    args += ["--battery", "3.9", "--csv", str(tmp_path / "t.csv")]
    assert main([*args, "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["calibrated_speed"] == 1.5
    assert s["peak_over_calibrated_speed"] == pytest.approx(s["peak_speed"] / 1.5, rel=1e-12)
    assert s["peak_over_calibrated_speed"] > 1.0
    assert main(args) == 0
    assert "the vehicle's calibration flights flew (1.50 m/s)" in capsys.readouterr().out
    # certify says the same of a trajectory file judged for that drone
    cert = ["certify", "lab_maze_1", "--trajectory", str(tmp_path / "t.csv")]
    cert += ["--vehicle", str(tmp_path / "cal.json"), "--battery", "3.9"]
    assert main([*cert, "--json"]) == 0
    c = json.loads(capsys.readouterr().out)
    assert c["peak_over_calibrated_speed"] == pytest.approx(s["peak_over_calibrated_speed"], 1e-3)
    assert main(cert) == 0
    assert "the drone's model is extrapolated there" in capsys.readouterr().out
    from quadlab.control.calibration import vehicle_params
    from quadlab.control.vehicle import CRAZYFLIE
    from quadlab.experiments.pipeline import _calibrated_speed

    del doc["max_speed"]
    (tmp_path / "cal.json").write_text(json.dumps(doc))
    assert vehicle_params(tmp_path / "cal.json", 3.9)[0].calibrated_speed is None
    assert _calibrated_speed(CRAZYFLIE) == {} and _calibrated_speed(None) == {}
