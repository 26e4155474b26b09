"""A Crazyflie export that always fits: the refit into at most 31 degree-7 pieces, its
checks, and reading trajectory files made elsewhere (either format, bad rows refused)."""

from __future__ import annotations

import numpy as np
import pytest
from quadlab.experiments.pipeline import AGGRESSIVE_LIMITS, make_trajectory
from quadlab.maps import load_world
from quadlab.trajopt import ExportError, min_snap
from quadlab.trajopt.exports import crazyflie_export, fit_crazyflie
from quadlab.trajopt.limits import scale_to_limits
from quadlab.trajopt.retime import retime
from quadlab.trajopt.trajectory_files import (
    CRAZYFLIE_MAX_PIECES,
    CSV_HEADER,
    crazyflie_header,
    crazyflie_rows,
    read_trajectory,
    write_crazyflie,
    write_csv,
)


def _long(pieces: int = 60):
    """A smooth spiral through ``pieces`` + 1 waypoints (min snap, degree 7)."""
    s = np.linspace(0.0, 1.0, pieces + 1)
    pts = np.column_stack(
        [1.5 * np.cos(5 * s) - 1.5, 1.5 * np.sin(5 * s), 1.0 + 0.4 * np.sin(9 * s)]
    )
    return min_snap(pts, speed=1.5)


def test_a_trajectory_that_fits_is_exported_as_it_is():
    tr = min_snap(np.array([[0, 0, 1.0], [1, 1, 1.2], [2, 0, 1.0]]), speed=1.0)
    fit = fit_crazyflie(tr)
    assert fit.trajectory is tr and not fit.refit and fit.max_error == 0.0
    assert fit.as_dict()["bytes"] == 132 * tr.num_segments


def test_a_long_trajectory_is_refit_within_1_cm_in_31_pieces():
    tr = _long()
    assert tr.num_segments == 60 > CRAZYFLIE_MAX_PIECES
    fit = fit_crazyflie(tr)
    assert fit.refit and fit.pieces == 31 and fit.bytes == 4092 <= 4096
    assert fit.trajectory.degree == 7
    t = np.linspace(0.0, tr.duration, 20001)
    err = np.linalg.norm(fit.trajectory.evaluate(t) - tr.evaluate(t), axis=1)
    assert err.max() <= fit.max_error + 1e-6 and fit.max_error < 0.01
    # continuous to the jerk at its breaks, and at rest at both ends like the original
    b = fit.trajectory.breaks[1:-1]
    for k in range(4):
        np.testing.assert_allclose(
            fit.trajectory.evaluate(b - 1e-9, k), fit.trajectory.evaluate(b + 1e-9, k), atol=1e-4
        )
        for end in (0.0, tr.duration):
            np.testing.assert_allclose(
                fit.trajectory.evaluate(end, k), tr.evaluate(end, k), atol=1e-7
            )


def test_a_retimed_trajectory_is_refit_within_1_cm():
    """The tracking retime's output (many short pieces, speed varying along the path) is
    what today's exports refused."""
    tr, _ = scale_to_limits(_long(12), AGGRESSIVE_LIMITS)
    grid = np.linspace(0.0, tr.duration, 400)
    speed = 1.0 - 0.6 * np.exp(-(((grid - 0.5 * tr.duration) / 0.4) ** 2))
    slow = retime(tr, grid, speed, knot_spacing=0.05)
    assert slow.num_segments > 2 * CRAZYFLIE_MAX_PIECES
    fit = fit_crazyflie(slow)
    assert fit.pieces <= 31 and fit.max_error < 0.01


def test_no_fit_within_the_tolerance_is_refused():
    with pytest.raises(ExportError, match=r"no 4 degree-7 pieces stay within 0.01 m"):
        fit_crazyflie(_long(), max_pieces=4)
    with pytest.raises(ExportError, match="max_pieces"):
        fit_crazyflie(_long(), max_pieces=40)
    with pytest.raises(ExportError, match="tolerance"):
        fit_crazyflie(_long(), tolerance=0.0)


def test_export_rechecks_the_margin_and_writes_the_file(tmp_path):
    w = load_world("lab_maze_1")
    res = make_trajectory(w, "min-snap", optimize_time=True)
    fit = crazyflie_export(res.trajectory, w, 0.25, res.limits, tmp_path / "cf.csv")
    assert fit.checks["keeps_margin"] and fit.checks["min_clearance"] >= 0.25
    back = read_trajectory(tmp_path / "cf.csv")
    assert back.num_segments == fit.pieces
    # a margin the trajectory does not keep: refused, nothing written
    with pytest.raises(ExportError, match=r"come within .*\(margin 0\.6 m"):
        crazyflie_export(res.trajectory, w, 0.6, res.limits, tmp_path / "no.csv")
    assert not (tmp_path / "no.csv").exists()


def test_read_trajectory_tells_the_formats_apart(tmp_path):
    tr = min_snap(np.array([[0, 0, 1.0], [1, 0.5, 1.2], [2, 0, 1.0]]), speed=1.0)
    write_csv(tr, tmp_path / "a.csv")
    write_crazyflie(tr, tmp_path / "b.csv")
    a, b = read_trajectory(tmp_path / "a.csv"), read_trajectory(tmp_path / "b.csv")
    t = np.linspace(0.0, tr.duration, 999)
    # the CSV is rebuilt through its 100 Hz samples (quintic Hermite: exact at them)
    np.testing.assert_allclose(a.evaluate(t), tr.evaluate(t), atol=1e-6)
    np.testing.assert_allclose(a.evaluate(t, 1), tr.evaluate(t, 1), atol=1e-4)
    np.testing.assert_allclose(b.evaluate(t), tr.evaluate(t), atol=1e-7)
    # Crazyswarm writes "Duration,x^0,..."
    text = (tmp_path / "b.csv").read_text().replace("duration", "Duration", 1)
    (tmp_path / "c.csv").write_text(text)
    assert read_trajectory(tmp_path / "c.csv").num_segments == tr.num_segments


@pytest.mark.parametrize(
    "body, match",
    [
        ("nan" + ",0" * 32, r"line 2, column 1 is not a finite number"),
        ("0" + ",0" * 32, r"line 2: piece 1 has duration 0 s \(expected > 0\)"),
        ("-1" + ",0" * 32, r"line 2: piece 1 has duration -1 s"),
        ("1" + ",0" * 30, r"expected 33 columns, got 31"),
        ("", r"no rows below the header"),
        ("1,a" + ",0" * 31, r"not a Crazyflie piece file"),
    ],
)
def test_bad_crazyflie_rows_are_refused(tmp_path, body, match):
    f = tmp_path / "cf.csv"
    f.write_text(crazyflie_header() + "\n" + body + ("\n" if body else ""))
    with pytest.raises(ExportError, match=match):
        read_trajectory(f)


def test_files_of_neither_format_and_bad_samples_are_refused(tmp_path):
    f = tmp_path / "x.csv"
    f.write_text("time,x,y,z\n0,0,0,0\n")
    with pytest.raises(ExportError, match=r"neither an exchange CSV .* got 'time,x,y,z'"):
        read_trajectory(f)
    f.write_text(CSV_HEADER + "\n" + ",".join(["0.5"] + ["0"] * 17) + "\n")
    with pytest.raises(ExportError, match="times must start at 0"):
        read_trajectory(f)
    with pytest.raises(ExportError, match="cannot read"):
        read_trajectory(tmp_path / "missing.csv")


def test_rows_of_the_fit_are_what_the_file_holds(tmp_path):
    fit = fit_crazyflie(_long())
    write_crazyflie(fit.trajectory, tmp_path / "cf.csv")
    back = read_trajectory(tmp_path / "cf.csv")
    np.testing.assert_allclose(crazyflie_rows(back), crazyflie_rows(fit.trajectory), rtol=1e-8)


COURSE_AND_LAB = [f"test_{n}" for n in ("maze", "window", "over_under", "forest", "saw")]
COURSE_AND_LAB += [f"test_lab_{i}" for i in (1, 2, 3)]
COURSE_AND_LAB += [f"maze_20{y}_{i}" for y in (22, 24, 26) for i in (1, 2, 3)]


@pytest.mark.parametrize("name", COURSE_AND_LAB)
def test_the_refit_export_keeps_the_margin_on_the_shared_maps(shared_map, name):
    """Each map's optimised trajectory, slowed near its middle by the tracking retime's
    machinery into far more than 31 pieces (as trackable trajectories are), exports in 31
    pieces within 1 cm that keep the 0.25 m margin by the margin rule and the limits."""
    w = load_world(shared_map(f"{name}.json"))
    margin = w.margin if w.margin is not None else 0.25  # the course's own, where it has one
    res = make_trajectory(w, "min-snap", optimize_time=True, margin=margin)
    tr = res.trajectory
    grid = np.linspace(0.0, tr.duration, 400)
    speed = 1.0 - 0.5 * np.exp(-(((grid - 0.5 * tr.duration) / (0.2 * tr.duration)) ** 2))
    slow = retime(tr, grid, speed, knot_spacing=min(0.1, tr.duration / 40))
    assert slow.num_segments > CRAZYFLIE_MAX_PIECES
    fit = crazyflie_export(slow, w, margin, res.limits)
    assert fit.refit and fit.pieces <= 31 and fit.max_error < 0.01
    assert fit.checks["keeps_margin"] and fit.checks["min_clearance"] >= margin
