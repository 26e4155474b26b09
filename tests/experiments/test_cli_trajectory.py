"""``quadlab trajectory``: exports and JSON summary."""

from __future__ import annotations

import json

import numpy as np
import pytest
from quadlab.experiments.cli import main
from quadlab.trajopt.trajectory_files import read_crazyflie, read_csv


def test_trajectory_min_snap_exports(tmp_path, capsys):
    csv, cf = tmp_path / "t.csv", tmp_path / "cf.csv"
    rc = main(
        [
            "trajectory",
            "lab_maze_1",
            "--kind",
            "min-snap",
            "--csv",
            str(csv),
            "--crazyflie",
            str(cf),
            "--json",
        ]
    )
    assert rc == 0
    s = json.loads(capsys.readouterr().out)
    assert {"duration", "segments", "generation_time", "peak_speed", "min_clearance"} <= s.keys()
    # the smooth kinds report the time-optimal bound along their path (wiring here; the
    # bound itself is checked against closed forms and toppra in test_phase_plane). It is
    # never below the rest-to-rest bang-bang time of a straight line of the path's length
    # under the same thrust, 2 sqrt(L / a_h) with a_h = sqrt(F^2 - g^2), nor above the
    # trajectory's own duration (which flies within the limits)
    assert s["duration_over_bound"] == pytest.approx(s["duration"] / s["time_optimal_bound"])
    tr = read_crazyflie(cf)
    t = np.linspace(0.0, tr.duration, 20001)
    length = np.linalg.norm(np.diff(tr.evaluate(t), axis=0), axis=1).sum()
    a_h = np.sqrt((0.8 * 19.17) ** 2 - 9.81**2)
    assert 2 * np.sqrt(length / a_h) <= s["time_optimal_bound"] < s["duration"]
    table = read_csv(csv)
    assert table[-1, 0] >= s["duration"] and len(table) >= 100 * s["duration"]
    assert read_crazyflie(cf).num_segments == s["segments"]


def test_trajectory_constant_velocity_text(tmp_path, capsys):
    assert main(["trajectory", "lab_maze_2", "--csv", str(tmp_path / "t.csv")]) == 0
    out = capsys.readouterr().out
    assert out.startswith("constant-velocity via astar") and "keeps the 0.25 m margin" in out
    main(["trajectory", "lab_maze_2", "--csv", str(tmp_path / "t.csv"), "--json"])
    # a polyline would have to stop at every corner: no bound is claimed for it
    assert "time_optimal_bound" not in json.loads(capsys.readouterr().out)


def test_trajectory_that_no_31_pieces_fit_exits_1(tmp_path, capsys):
    """A constant-velocity polyline of 59 pieces has corners no smooth fit follows within
    1 cm: refused with the fit's error, nothing written. A well-formed request without a
    safe answer (a property of the trajectory, not bad input): exit 1."""
    rc = main(
        [
            "trajectory",
            "lab_maze_3",
            "--csv",
            str(tmp_path / "t.csv"),
            "--crazyflie",
            str(tmp_path / "c.csv"),
        ]
    )
    assert rc == 1
    err = capsys.readouterr().err
    assert err.startswith("quadlab: refused: no 31 degree-7 pieces stay within 0.01 m")
    assert "(59 pieces)" in err and err.count("\n") == 1
    assert not (tmp_path / "c.csv").exists() and not (tmp_path / "t.csv").exists()


def test_trajectory_bad_speed_exits_2(tmp_path, capsys):
    assert (
        main(["trajectory", "lab_maze_1", "--speed", "-1", "--csv", str(tmp_path / "t.csv")]) == 2
    )
    assert capsys.readouterr().err.count("\n") == 1


def test_optimize_time_is_flight_ready_in_the_lab_loops_unless_told(tmp_path, capsys):
    """The issue's command line gives a trajectory certified across the lab's loops'
    scenarios (the report's controller direct, and the firmware loops where installed),
    planned against the firmware's thrust ceiling; 'none' gives the uncertified optimised
    one."""
    from quadlab.control.firmware import firmware_available
    from quadlab.control.scenarios import LAB_LOOPS

    args = ["trajectory", "lab_maze_1", "--kind", "min-snap", "--optimize-time", "--json"]
    assert main([*args, "--csv", str(tmp_path / "t.csv"), "--limit"]) == 0
    s = json.loads(capsys.readouterr().out)
    loops = set(LAB_LOOPS) if firmware_available() else set()
    assert s["kind"] == "min-snap-flight-ready" and s["flight_ready"]
    assert set(s["scenario_setups"]) == {"report"} | loops
    assert s["worst_clearance"] >= 0.25 and s["keeps_margin"]
    assert s["duration"] / s["point_mass_limit"] == pytest.approx(s["duration_over_point_mass"])
    if loops:  # 80 % of the firmware's 0.48 N over 30 g (16.0 m/s^2), not of 19.17 m/s^2
        assert s["peak_thrust_ratio"] <= 0.8 + 1e-9
        assert s["peak_thrust_ratio"] * 0.48 / 0.030 <= 0.8 * 16.0 + 1e-6
    assert main([*args, "--csv", str(tmp_path / "t.csv"), "--trackable-by", "none"]) == 0
    assert json.loads(capsys.readouterr().out)["kind"] == "min-snap-optimized"


def test_a_goal_too_close_for_the_scenarios_exits_1_saying_why(tmp_path, capsys):
    # a goal 0.26 m above a block: the report controller's hover there sags 5.8 cm with 5 %
    # less thrust, and no end point within the goal tolerance leaves it the room (it would
    # have to rise 5.3 cm, and its hovers then reach 0.11 m above the goal): a well-formed
    # request without a flight-ready answer exits 1 (as certify does) before any round,
    # with one line saying how close the hovers come
    world = {
        "bounds": {"extents": [0, 4, 0, 2, 0, 1.6]},
        "blocks": [{"extents": [2.9, 4, 0, 2, 0, 0.5]}],
        "start": [0.5, 1.0, 1.2],
        "goal": [3.6, 1.0, 0.76],
    }
    path = tmp_path / "low_goal.json"
    path.write_text(json.dumps(world))
    args = ["trajectory", str(path), "--kind", "min-snap", "--optimize-time"]
    args += ["--trackable-by", "report", "--csv", str(tmp_path / "t.csv")]
    assert main(args) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("quadlab: not flight-ready: low_goal: the goal [3.6, 1.0, 0.76]")
    assert "\n" not in err
    assert "settle up to 5.8 cm below and 5.5 cm above their setpoint" in err
    assert "within 4.2 cm of the goal keeps 0.25 m over that range (at the goal: 0.202 m)" in err
    assert not (tmp_path / "t.csv").exists()


def test_an_optimiser_that_does_not_converge_exits_1_in_one_line(tmp_path, capsys, monkeypatch):
    # a SolverError is no bad input: a well-formed request without an answer (exit 1), said
    # in one line, and nothing written
    import quadlab.experiments.pipeline as pipeline
    from quadlab.trajopt import SolverError

    def fail(*args, **kwargs):
        raise SolverError(
            "the corridor problem did not converge: piece 3 breaks the thrust bound\nmore"
        )

    monkeypatch.setattr(pipeline, "make_trajectory", fail)
    args = ["trajectory", "lab_maze_1", "--kind", "min-snap", "--optimize-time"]
    assert main([*args, "--csv", str(tmp_path / "t.csv")]) == 1
    err = capsys.readouterr().err
    assert (
        err
        == "quadlab: solver failed: the corridor problem did not converge: piece 3 breaks the thrust bound\n"
    )
    assert not (tmp_path / "t.csv").exists()


def test_the_text_line_says_when_the_nominal_flight_arrives_and_a_missing_limit(
    tmp_path, capsys, monkeypatch
):
    # the point-mass limit is a figure to report against: when IPOPT fails from both
    # starts the trajectory is still given (exit 0) and the line says why the figure is
    # missing, beside when the nominal flight is at the goal
    import quadlab.trajopt.spatiotemporal.ipopt_backend as backend
    from quadlab.trajopt import SolverError

    def fail(*args, **kwargs):
        raise SolverError("IPOPT: restoration failed (test)")

    monkeypatch.setattr(backend, "solve_point_mass", fail)
    args = ["trajectory", "lab_maze_1", "--kind", "min-snap", "--optimize-time", "--limit"]
    args += ["--trackable-by", "report", "--csv", str(tmp_path / "t.csv")]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "no point-mass limit (IPOPT: restoration failed (test))" in out
    ft = float(out.split("the nominal flight at the goal in ")[1].split(" s")[0])
    assert 1.0 < ft < 1.6  # (1.50 s measured)


def test_trajectory_json_says_where_the_time_went(tmp_path, capsys):
    """timings_s (guide, corridor, optimisation, certification, limit) and the optimiser's
    iterations over every round; the point-mass limit only with --limit (0 s without)."""
    args = ["trajectory", "lab_maze_1", "--kind", "min-snap", "--optimize-time", "--json"]
    args += ["--trackable-by", "report", "--csv", str(tmp_path / "t.csv")]
    assert main(args) == 0
    s = json.loads(capsys.readouterr().out)
    t = s["timings_s"]
    assert set(t) == {"guide", "corridor", "optimisation", "certification", "limit"}
    assert t["limit"] == 0.0 and "point_mass_limit" not in s
    assert all(v >= 0 for v in t.values()) and t["optimisation"] > 0 and t["certification"] > 0
    assert isinstance(s["iterations"], int) and s["iterations"] > 0
    assert main([*args, "--limit"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["timings_s"]["limit"] > 0 and s["point_mass_limit"] > 0
