"""``quadlab plan``: JSON output, no-path exit 1, bad input exit 2."""

from __future__ import annotations

import json

import pytest
from quadlab.experiments.cli import main


def test_plan_json(capsys):
    assert main(["plan", "lab_maze_1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {"method", "path", "length", "expanded", "planning_time", "margin"} <= out.keys()
    assert out["method"] == "astar" and out["margin"] == 0.25
    assert out["path"][0] == [-1.7, -1.6, 1.0] and out["path"][-1] == [-0.1, 1.4, 1.2]


def test_plan_text_with_options(capsys):
    args = ["plan", "lab_maze_3", "--method", "dijkstra", "--margin", "0.12", "--shortcut"]
    assert main([*args, "--start", "2.5", "-1.6", "0.75", "--goal", "-1.7", "-1.6", "1.0"]) == 0
    assert capsys.readouterr().out.startswith("dijkstra:")


def test_plan_wide_berth(capsys):
    assert main(["plan", "lab_maze_1", "--shortcut", "--json"]) == 0
    short = json.loads(capsys.readouterr().out)
    args = ["plan", "lab_maze_1", "--shortcut", "--json", "--clearance-weight", "3"]
    assert main([*args, "--preferred-clearance", "0.5"]) == 0
    wide = json.loads(capsys.readouterr().out)
    assert wide["path"] != short["path"] and wide["min_clearance"] >= 0.25
    assert short["length"] < wide["length"] < 1.3 * short["length"]


def test_plan_no_path_exits_1(capsys, shared_map):
    assert main(["plan", str(shared_map("test_impossible.json")), "--margin", "0.1"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no path" in err


@pytest.mark.parametrize(
    "args",
    [
        ["plan", "lab_maze_1", "--start", "9", "9", "9"],
        ["plan", "lab_maze_1", "--margin", "-1"],
        ["plan", "lab_maze_1", "--resolution", "0"],
        ["plan", "lab_maze_1", "--method", "nope"],
        ["plan", "nowhere_map"],
        ["plan", "lab_maze_1", "--clearance-weight", "-2"],
        ["plan", "lab_maze_1", "--method", "rrtconnect", "--clearance-weight", "2"],
    ],
)
def test_plan_bad_input_exits_2(capsys, args):
    assert main(args) == 2
    assert capsys.readouterr().err.count("\n") == 1
