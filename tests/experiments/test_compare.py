"""``quadlab compare`` and ``quadlab export``: rows, files, resume, failed rows, bad names."""

from __future__ import annotations

import json

import pytest
from quadlab.experiments.cli import main
from quadlab.experiments.combos import ROW_KEYS, Combination, run_combination
from quadlab.experiments.compare import run_compare


def test_compare_writes_rows_files_and_resumes(tmp_path, capsys):
    out = tmp_path / "run"
    args = [
        "compare",
        "lab_maze_1",
        "--out",
        str(out),
        "--jobs",
        "2",
        "--planners",
        "astar",
        "dijkstra",
        "--no-progress",
        "--no-topp",
    ]
    assert main(args) == 0
    table = capsys.readouterr().out
    assert "min-snap-flight-ready" in table and "6/6 combinations succeeded" in table
    rows = json.loads((out / "results.json").read_text())
    assert len(rows) == 6 and set(ROW_KEYS) <= rows[0].keys()
    by = {(r["planner"], r["trajectory"]): r for r in rows}
    cv, opt = by[("astar", "constant-velocity")], by[("astar", "min-snap-flight-ready")]
    assert cv["success"] and opt["success"] and opt["flight_time"] < cv["flight_time"] / 2
    assert opt["min_clearance"] >= 0.25 and opt["peak_thrust_ratio"] <= 0.8 + 1e-9
    csv_lines = (out / "results.csv").read_text().splitlines()
    assert len(csv_lines) == 7 and csv_lines[0].startswith("map,planner,trajectory,success")
    for f in (
        "flight_times.png",
        "step_response_z.png",
        "lab_maze_1_min-snap-flight-ready_paths.png",
        "lab_maze_1_constant-velocity_time.png",
    ):
        assert (out / f).read_bytes()[:4] == b"\x89PNG", f
    # an interrupted run: drop two rows from the journal and run again: only those are flown
    journal = (out / "results.jsonl").read_text().splitlines()
    (out / "results.jsonl").write_text(
        "\n".join(journal[:4]) + "\n" + journal[4][:10]
    )  # last line cut
    seen = []
    again = run_compare(
        out, ["lab_maze_1"], ["astar", "dijkstra"], jobs=1, progress=seen.append, topp=False
    )
    assert len(seen) == 2 and len(again) == 6


def test_a_failing_combination_is_a_row(shared_map):
    row = run_combination(
        Combination(str(shared_map("test_impossible.json")), "astar", "constant-velocity")
    )
    assert row["success"] is False and row["status"] == "failed" and "no path" in row["reason"]


@pytest.mark.parametrize(
    "args",
    [
        ["compare", "no_such_map", "--out", "OUT"],
        ["compare", "lab_maze_1", "--out", "OUT", "--planners", "teleport"],
        ["compare", "lab_maze_1", "--out", "OUT", "--trajectories", "warp"],
        ["compare", "lab_maze_1", "--out", "OUT", "--jobs", "0"],
        [
            "export",
            "lab_maze_1",
            "--out",
            "OUT",
            "--kind",
            "min-snap-flight-ready",
            "--trackable-by",
            "none",
        ],
    ],
)
def test_compare_bad_names_exit_2(tmp_path, capsys, args):
    args = [a.replace("OUT", str(tmp_path / "o")) for a in args]
    assert main(args) == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_export_writes_everything(tmp_path, capsys):
    out = tmp_path / "export"
    # the optimised trajectory without certification (the flight-ready one, certified in the
    # lab's loops, is tested through ``quadlab trajectory`` and below): the export flies it
    # in every loop itself
    args = ["export", "lab_maze_1", "--kind", "min-snap-optimized", "--trackable-by", "none"]
    assert main([*args, "--out", str(out)]) == 0
    doc = json.loads((out / "export.json").read_text())
    assert {"settings", "margins", "limits", "software", "simulation", "crazyflie"} <= doc.keys()
    from quadlab.control.firmware import firmware_available
    from quadlab.control.scenarios import LAB_LOOPS
    from quadlab.trajopt.trajectory_files import read_crazyflie

    loops = list(LAB_LOOPS) if firmware_available() else []
    assert doc["settings"]["trackable_by"] == []
    assert doc["flown_in"] == ["report", *loops]
    for name, f in doc["flights"].items():
        assert f["keeps_margin"] and not f["left_bounds"] and f["min_clearance"] >= 0.25, name
    pieces = read_crazyflie(out / "crazyflie.csv")
    assert pieces.num_segments == doc["crazyflie"]["pieces"] <= 31
    assert doc["crazyflie"]["bytes"] == 132 * pieces.num_segments
    assert (
        doc["software"]["numpy"]
        and doc["simulation"]["success"]
        and doc["crazyflie"]["file"] == "crazyflie.csv"
    )
    assert (
        (out / "trajectory.csv").exists()
        and (out / "crazyflie.csv").exists()
        and (out / "flight.png").exists()
    )


@pytest.mark.parametrize("margin, success", [(0.12, True), (0.30, None)])
def test_a_rows_verdict_follows_its_own_margin(margin, success):
    """The contact radius of a row's flight is its margin: at 0.12 m the report's constant
    velocity through the lab's hurdle keeps about 0.21 m and succeeds (with the old fixed
    0.25 m radius it was called a collision); at 0.30 m a success means 0.30 m was kept."""
    row = run_combination(Combination("lab_maze_3", "astar", "constant-velocity", margin=margin))
    if success is not None:
        assert row["success"] is success and row["status"] == "completed"
        assert margin <= row["min_clearance"] < 0.25
    assert row["success"] == (row["status"] == "completed" and row["min_clearance"] >= margin)
    ok = Combination("lab_maze_1", "astar", "constant-velocity", margin=margin)
    row = run_combination(ok)
    assert row["success"] and row["min_clearance"] >= margin


def test_export_of_the_flight_ready_trajectory_records_its_certificate(tmp_path):
    out = tmp_path / "ready"
    args = ["export", "lab_maze_1", "--kind", "min-snap-flight-ready", "--trackable-by", "report"]
    assert main([*args, "--out", str(out)]) == 0
    doc = json.loads((out / "export.json").read_text())
    t = doc["trajectory"]
    assert t["kind"] == "min-snap-flight-ready" and t["flight_ready"]
    assert t["scenario_setups"] == ["report"] and t["worst_clearance"] >= 0.25
    assert doc["settings"]["trackable_by"] == ["report"]
    assert doc["crazyflie"]["pieces"] <= 31
    for name, f in doc["flights"].items():
        assert f["keeps_margin"] and not f["left_bounds"], name
    # every file records the certificate: export.json, the CSV's record line, the JSON
    # beside the Crazyflie file; and a file exported again keeps its own record
    from quadlab.trajopt.trajectory_files import read_record

    cert = doc["certificate"]
    assert cert["setups"] == ["report"] and cert["flight_ready"] and cert["quadlab"]
    assert cert["worst"]["min_clearance"] == pytest.approx(t["worst_clearance"])
    assert read_record(out / "trajectory.csv")["certificate"] == cert
    assert read_record(out / "crazyflie.csv")["certificate"] == cert
    again = tmp_path / "again"
    assert (
        main(
            [
                "export",
                "lab_maze_1",
                "--trajectory",
                str(out / "crazyflie.csv"),
                "--out",
                str(again),
            ]
        )
        == 0
    )
    doc2 = json.loads((again / "export.json").read_text())
    assert doc2["certificate"] == cert and doc2["record"]["source_file"].endswith("crazyflie.csv")


def test_a_combination_flies_the_vehicle_it_names():
    """compare --vehicle: the row flies that drone and states its thrust as a share of that
    drone's rotors (a weaker one uses more of its own for the same trajectory)."""
    from quadlab.control import CRAZYFLIE
    from quadlab.control.calibration import VehicleFile

    weak = VehicleFile(mass=0.027, thrust_cubic=(0.02155, 0.02214, -0.00909, 0.00230))
    veh = weak.params(3.9)
    base = run_combination(Combination("lab_maze_1", "astar", "constant-velocity"))
    row = run_combination(Combination("lab_maze_1", "astar", "constant-velocity", vehicle=veh))
    assert row["success"] and base["success"]
    weaker = CRAZYFLIE.max_acceleration / veh.max_acceleration  # 19.17 / 15.7 m/s^2
    assert row["peak_thrust_ratio"] == pytest.approx(base["peak_thrust_ratio"] * weaker, rel=1e-9)
