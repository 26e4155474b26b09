"""What the README promises and nothing else tested: the report preset, the report-question
sweep and the scheduler's exit codes, every exported kind with its fallback and exit 1, the
OMPL planners and RRT-Connect rows through the command line, compare's time-optimal column,
the yaw columns of both exports, and what the figures draw."""

from __future__ import annotations

import json

import numpy as np
import pytest
from quadlab.experiments.cli import main
from quadlab.planners import OMPL_PLANNERS


@pytest.mark.slow
def test_compare_preset_report(tmp_path, capsys):
    """The report's three legs (constant velocity and flight-ready), its margin advice and the
    hurdle experiment: the slow flight with a reduced margin goes through the hurdle's
    opening, the fast one touches its edge, the normal margin goes around."""
    out = tmp_path / "report"
    assert main(["compare", "--preset", "report", "--out", str(out), "--no-progress"]) == 0
    rows = json.loads((out / "results.json").read_text())
    assert {(r["map"], r["trajectory"]) for r in rows} == {
        (f"lab_maze_{i}", k)
        for i in (1, 2, 3)
        for k in ("constant-velocity", "min-snap-flight-ready")
    }
    doc = json.loads((out / "report.json").read_text())
    assert doc["alpha"] > 1.0 and len(doc["advised_margin_legs"]) == 3
    slow, fast, normal = doc["hurdle"]
    assert slow["through_hurdle"] and slow["status"] == "completed"
    assert fast["through_hurdle"] and fast["status"] == "collided"
    assert not normal["through_hurdle"] and normal["status"] == "completed"
    text = capsys.readouterr().out
    assert "hurdle, reduced margin, at speed" in text and (out / "hurdle.png").exists()


@pytest.mark.slow
def test_sweep_report_question(tmp_path, capsys):
    assert main(["sweep", "report-question", "--out", str(tmp_path / "s")]) == 0
    text = capsys.readouterr().out
    assert "one-parameter-set-for-every-leg" in text and "best single set" in text
    rows = json.loads((tmp_path / "s" / "results.json").read_text())
    assert len(rows) == 2 * 3 * 2 * 3 * 3  # margin x thrust x settling x seed x legs
    assert all(r["min_clearance"] >= r["point"]["margin"] for r in rows if r["success"])


@pytest.mark.parametrize(
    "address",
    ["not an address", pytest.param("tcp://127.0.0.1:9", marks=pytest.mark.slow)],  # 10 s wait
)
def test_sweep_scheduler_that_cannot_be_reached_exits_2(tmp_path, capsys, address):
    cfg = tmp_path / "s.json"
    cfg.write_text(
        json.dumps(
            {
                "name": "s",
                "maps": ["lab_maze_1"],
                "planner": "astar",
                "trajectory": "constant-velocity",
                "grid": {"seed": [0]},
            }
        )
    )
    assert main(["sweep", str(cfg), "--out", str(tmp_path / "o"), "--scheduler", address]) == 2
    lines = [ln for ln in capsys.readouterr().err.splitlines() if "quadlab:" in ln]
    assert len(lines) == 1 and lines[0].startswith("quadlab: error: scheduler: cannot connect")


@pytest.mark.parametrize("kind", ["constant-velocity", "min-snap"])
def test_export_every_kind(tmp_path, kind):
    out = tmp_path / kind
    assert main(["export", "lab_maze_1", "--kind", kind, "--out", str(out)]) == 0
    doc = json.loads((out / "export.json").read_text())
    assert doc["settings"]["kind"] == kind and doc["crazyflie"]["file"] == "crazyflie.csv"
    assert all(f["keeps_margin"] for f in doc["flights"].values())


def test_export_without_a_crazyflie_file_falls_back_and_a_failed_flight_exits_1(tmp_path):
    # a 46-piece polyline has corners no 31 smooth pieces follow within 1 cm: exported
    # without the Crazyflie file (and so not flown onboard), the rest as usual
    out = tmp_path / "cv"
    assert main(["export", "lab_maze_2", "--kind", "constant-velocity", "--out", str(out)]) == 0
    doc = json.loads((out / "export.json").read_text())
    assert (
        doc["crazyflie"]["file"] is None and "no 31 degree-7 pieces" in doc["crazyflie"]["reason"]
    )
    assert not (out / "crazyflie.csv").exists() and (out / "trajectory.csv").exists()
    assert all(not n.startswith("onboard") for n in doc["flown_in"])
    # plain minimum snap at 1 m/s bulges into lab_maze_2's boxes: the flights fail, exit 1
    out = tmp_path / "ms"
    assert main(["export", "lab_maze_2", "--kind", "min-snap", "--out", str(out)]) == 1
    doc = json.loads((out / "export.json").read_text())
    assert not any(f["keeps_margin"] for f in doc["flights"].values())


@pytest.mark.parametrize("method", list(OMPL_PLANNERS))
def test_every_ompl_planner_through_the_command_line(capsys, method):
    assert main(["plan", "lab_maze_1", "--method", method, "--seed", "3", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["method"] == method and r["min_clearance"] >= 0.25
    # A* with shortcuts on this leg is 3.7 m; no valid route is shorter than 0.97x of it
    assert r["length"] > 0.97 * 3.69


def test_compare_rrtconnect_rows_and_the_time_optimal_column(tmp_path, capsys):
    out = tmp_path / "c"
    args = ["compare", "lab_maze_1", "--planners", "astar", "rrtconnect", "--kinds"]
    args += ["constant-velocity", "min-snap-optimized", "--out", str(out), "--no-progress"]
    assert main(args) == 0
    rows = json.loads((out / "results.json").read_text())
    assert {r["planner"] for r in rows} == {"astar", "rrtconnect"} and len(rows) == 4
    for r in rows:
        assert r["success"] and r["min_clearance"] >= 0.25, r
        if r["trajectory"] == "min-snap-optimized":  # flight over the bound along the path
            assert 1.0 < r["topp_ratio"] < 3.0
        else:
            assert r["topp_ratio"] is None  # a polyline's corners need stops: no bound
    assert "/TOPP" in capsys.readouterr().out


def test_the_yaw_columns_of_both_exports(tmp_path):
    """A trajectory that turns while it flies: the CSV's yaw and yaw-rate columns and the
    Crazyflie pieces' yaw coefficients carry it, and the firmware evaluates that yaw."""
    from quadlab.trajopt import PiecewisePolynomial, min_snap
    from quadlab.trajopt.trajectory_files import (
        read_crazyflie,
        read_csv,
        write_crazyflie,
        write_csv,
    )

    tr = min_snap(np.array([[0, 0, 1.0], [1, 0.5, 1.2], [2, 0, 1.0]]), speed=1.0)
    c = tr.coeffs.copy()
    c[0, 1, 3], c[1, 0, 3] = 0.4, 0.4 * tr.durations[0]  # yaw = 0.4 t, continuous
    c[1, 1, 3] = 0.4
    yawing = PiecewisePolynomial(tr.breaks, c)
    write_csv(yawing, tmp_path / "t.csv")
    table = read_csv(tmp_path / "t.csv")
    inside = table[:, 0] <= yawing.duration
    np.testing.assert_allclose(table[inside, 16], 0.4 * table[inside, 0], atol=1e-7)
    np.testing.assert_allclose(table[inside, 17], 0.4, atol=1e-7)
    write_crazyflie(yawing, tmp_path / "cf.csv")
    back = read_crazyflie(tmp_path / "cf.csv")
    t = np.linspace(0.0, yawing.duration, 101)
    np.testing.assert_allclose(back.yaw(t), 0.4 * t, atol=1e-7)
    from quadlab.control.firmware import firmware_available

    if firmware_available():
        from quadlab.control.firmware import FirmwarePlanner
        from quadlab.trajopt.trajectory_files import crazyflie_rows

        fp = FirmwarePlanner(crazyflie_rows(back))
        ev = fp._fw.piecewise_eval(fp._traj, 1.0)
        assert ev.yaw == pytest.approx(0.4, abs=1e-6)


def test_the_flight_figure_draws_the_paths_obstacles_and_axes():
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.collections import PolyCollection
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection
    from quadlab.control import simulate
    from quadlab.experiments.figures import flight_figure
    from quadlab.experiments.pipeline import make_trajectory
    from quadlab.maps import load_world

    w = load_world("lab_maze_1")
    res = make_trajectory(w, "min-snap", optimize_time=True)
    log = simulate(res.trajectory, w)
    fig = flight_figure(w, res.plan.path, res.trajectory, log, "title")
    ax3, ax2 = fig.axes[:2]
    for ax in (ax3, ax2):
        labels = [ln.get_label() for ln in ax.get_lines()]
        assert {"planned path", "trajectory", "flown"} <= set(labels)
    flown = next(ln for ln in ax2.get_lines() if ln.get_label() == "flown")
    np.testing.assert_allclose(flown.get_xydata(), log.positions[:, :2])
    # every box drawn: a filled rectangle each in the top view, faces in the 3-D view
    assert len(ax2.patches) == len(w.blocks)
    assert any(isinstance(c, (Poly3DCollection, PolyCollection)) for c in ax3.collections)
    assert ax2.get_xlabel() == "x (m)" and ax2.get_ylabel() == "y (m)"
    assert fig._suptitle.get_text() == "title"
