"""``quadlab fly``: the JSON figures, a plot, and exit codes."""

from __future__ import annotations

import json

import pytest
from quadlab.experiments.cli import main

KEYS = {
    "success",
    "reached_goal",
    "collided",
    "flight_time",
    "flight_distance",
    "planning_time",
    "trajectory_time",
    "min_clearance",
    "max_tracking_error",
    "rms_tracking_error",
    "sim_wall_time",
}


def test_fly_json_and_plot(tmp_path, capsys):
    png = tmp_path / "fly.png"
    assert main(["fly", "lab_maze_1", "--json", "--plot", str(png)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert KEYS <= out.keys()
    assert out["success"] and not out["collided"] and out["min_clearance"] >= 0.25
    assert 3.5 < out["flight_time"] < 6.0  # 4.0 m at 1 m/s plus settling
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_fly_bad_input_exits_2(capsys):
    assert main(["fly", "lab_maze_1", "--speed", "0"]) == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_a_failed_flight_exits_1_with_strict_json(capsys):
    """The report's hurdle experiment, judged with the Crazyflie's physical radius (7 cm,
    ``report_maze.HURDLE_RADIUS``; the course's 0.25 m would call any pass through the
    0.48 m opening a contact): with a reduced margin the slow flight passes through it, the
    one at 2 m/s overshoots into the edge."""
    base = ["fly", "lab_maze_3", "--margin", "0.1", "--robot-radius", "0.07", "--json"]
    assert main([*base, "--speed", "0.3"]) == 0
    slow = json.loads(capsys.readouterr().out)
    assert slow["success"] and 0.07 <= slow["min_clearance"] < 0.25
    assert main([*base, "--speed", "2"]) == 1
    text = capsys.readouterr().out
    out = json.loads(text, parse_constant=lambda c: (_ for _ in ()).throw(ValueError(c)))
    assert out["collided"] and out["min_clearance"] < 0.07
    assert out["flight_time"] is None and "NaN" not in text


def test_an_optimised_flight_reports_its_ratio_to_the_bound(capsys):
    args = ["fly", "lab_maze_1", "--kind", "min-snap", "--optimize-time", "--json"]
    assert main([*args, "--trackable-by", "none"]) == 0
    out = json.loads(capsys.readouterr().out)
    # wiring (the bound is checked against closed forms in test_phase_plane): the flight's
    # ratio to it, measured 1.45 (1.79 s over 1.24 s); a flight cannot beat the bound by
    # more than the last 0.1 m it is allowed to miss, and the bar is 1.5
    assert out["flight_over_bound"] == pytest.approx(out["flight_time"] / out["time_optimal_bound"])
    assert 1.0 < out["flight_over_bound"] <= 1.5


LOOP_KEYS = KEYS | {"loop", "controller", "nan_outputs"}


@pytest.mark.parametrize(
    "loop, controller, extra",
    [
        ("onboard", "lee", {"uploaded_pieces"}),
        ("onboard", None, {"uploaded_pieces"}),
        ("offboard", "report", {"link", "firmware_controller", "dropped_packets"}),
    ],
)
def test_fly_in_the_firmware_loops(firmware, capsys, loop, controller, extra):
    args = ["fly", "lab_maze_1", "--kind", "min-snap", "--loop", loop, "--json"]
    assert main(args + (["--controller", controller] if controller else [])) == 0
    out = json.loads(capsys.readouterr().out)
    assert LOOP_KEYS | extra <= out.keys()
    assert out["loop"] == loop and out["controller"] == (controller or "mellinger")
    assert out["success"] and out["min_clearance"] >= 0.25
    if loop == "offboard":
        assert out["link"] == {"rate": 100.0, "latency": 0.015, "drop_rate": 0.0}


@pytest.mark.parametrize("fmt", ["--csv", "--crazyflie"])
def test_fly_a_trajectory_file_without_planning(firmware, tmp_path, capsys, fmt):
    f = tmp_path / "t.csv"
    args = ["trajectory", "lab_maze_2", "--kind", "min-snap", "--optimize-time"]
    args += ["--trackable-by", "none", "--csv", str(tmp_path / "x.csv")]
    assert main(args + ([fmt, str(f)] if fmt == "--crazyflie" else []) + ["--json"]) == 0
    if fmt == "--csv":
        f = tmp_path / "x.csv"
    capsys.readouterr()
    assert main(["fly", "lab_maze_2", "--trajectory", str(f), "--loop", "onboard", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["trajectory_file"] == str(f) and out["kind"] == "file" and out["planner"] is None
    assert out["success"] and out["min_clearance"] >= 0.25
    assert out["uploaded_pieces"] <= 31
    # the file flies as the trajectory it was written from (planned and flown in one go):
    # the same pieces to 9 digits, or the CSV's 100 Hz samples rebuilt (1 ms, 1 mm)
    assert main(["fly", "lab_maze_2", *args[2:7], "--loop", "onboard", "--json"]) == 0
    direct = json.loads(capsys.readouterr().out)
    assert out["flight_time"] == pytest.approx(direct["flight_time"], abs=1.5e-3)
    assert out["min_clearance"] == pytest.approx(direct["min_clearance"], abs=1e-3)


@pytest.mark.parametrize(
    "args, message",
    [
        (["--loop", "sideways"], "argument --loop: invalid choice: 'sideways'"),
        (["--controller", "mellinger"], "controller 'mellinger' cannot fly the direct loop"),
        (["--loop", "offboard", "--latency", "-0.01"], "link latency must be in [0, 1] s"),
        (["--loop", "onboard", "--controller", "nope"], "argument --controller: invalid choice"),
        (["--trajectory", "MISSING"], "cannot read"),
        (["--trajectory", "NEITHER"], "neither an exchange CSV"),
        (["--trajectory", "BADROW"], "line 2: piece 1 has duration 0 s"),
    ],
)
def test_fly_bad_loop_or_file_exits_2_with_one_line(tmp_path, capsys, args, message):
    from quadlab.trajopt.trajectory_files import crazyflie_header

    (tmp_path / "neither.csv").write_text("a,b\n1,2\n")
    (tmp_path / "badrow.csv").write_text(crazyflie_header() + "\n0" + ",0" * 32 + "\n")
    names = {
        "MISSING": tmp_path / "missing.csv",
        "NEITHER": tmp_path / "neither.csv",
        "BADROW": tmp_path / "badrow.csv",
    }
    args = [str(names.get(a, a)) for a in args]
    assert main(["fly", "lab_maze_1", *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err


def test_fly_without_the_firmware_bindings_says_how_to_install_them(no_firmware, capsys):
    assert main(["fly", "lab_maze_1", "--kind", "min-snap", "--loop", "onboard"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "pip install ../shared/crazyflie-firmware/" in err
