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
    # the report's hurdle experiment: a reduced margin at 2 m/s overshoots into the edge
    assert main(["fly", "lab_maze_3", "--margin", "0.1", "--speed", "2", "--json"]) == 1
    text = capsys.readouterr().out
    out = json.loads(text, parse_constant=lambda c: (_ for _ in ()).throw(ValueError(c)))
    assert out["collided"] and out["flight_time"] is None and "NaN" not in text


def test_an_optimised_flight_reports_its_ratio_to_the_bound(capsys):
    args = ["fly", "lab_maze_1", "--kind", "min-snap", "--optimize-time", "--json"]
    assert main([*args, "--trackable-by", "none"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["flight_over_bound"] == pytest.approx(out["flight_time"] / out["time_optimal_bound"])
    assert 1.0 < out["flight_over_bound"] < 2.0  # measured 1.45 (1.79 s over 1.24 s)
