"""Regression over maps: the default pipeline against tests/regression/baseline.json.

The default pipeline is the flight-ready trajectory certified across the report
controller's scenarios. A map fails when it fails where the baseline succeeded, flies more
than 5 % slower, or keeps more than 2 cm less clearance; a map the baseline could not make
flight-ready must still fail for the same reason. A few rows are anchored to figures
derived independently of the baseline: the empty room's duration between two closed forms
along its line, and the course maps' planned lengths to the course's own expected path
lengths.
A flight-ready trajectory is a local optimum, and the floating-point path (the BLAS kernel
numpy picks for the CPU) can move it: corridor_maze keeps 0.275 m with OpenBLAS's Haswell
or Zen kernels, 0.285 m with its Sandybridge one and 0.300 m on the machine that first
recorded it, so its row holds the lowest of these.
Updating the baseline is a deliberate, reviewed change:
``python -m quadlab.experiments.regression --update tests/regression/baseline.json MAP...``.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from quadlab.experiments.regression import SETUPS, compare_to_baseline, fly_default
from quadlab.maps import bundled_names

BASELINE = json.loads((Path(__file__).parent / "baseline.json").read_text())


TARGETS = {
    "test_maze.json": 4.40,
    "maze_2022_1.json": 2.29,
    "maze_2022_2.json": 1.44,
    "maze_2022_3.json": 2.65,
}
"""s: issue 14's flown-time targets for quadlab's controller in the direct loop (the
flight-ready trajectory certified across the report controller's scenarios, flown
nominally: the rows' own figures)."""

SLOW = {"corridor_maze", "test_forest.json", "test_over_under.json", "maze_2022_3.json"}
"""Rows whose flight-ready trajectory takes over 10 s to optimise and certify here (many
pieces); the rest run in the quick subset too."""


def _source(key: str, shared_map) -> str:
    if key in bundled_names() or key.startswith("lab_maze_seed"):
        return key
    return str(shared_map(key))


@pytest.mark.parametrize(
    "key", [pytest.param(k, marks=pytest.mark.slow) if k in SLOW else k for k in sorted(BASELINE)]
)
def test_no_regression(key, shared_map):
    got = fly_default(_source(key, shared_map))
    base = BASELINE[key]
    if not base["success"]:
        # a map the baseline could not make flight-ready still fails, for the same reason
        # (the text before its figures)
        assert not got["success"]
        assert got["reason"].split(";")[0] == base["reason"].split(";")[0], got["reason"]
        return
    assert got["success"], f"{key}: {got['reason']}"
    if got["min_clearance"] is not None:
        assert got["min_clearance"] >= got["margin"]
    problem = compare_to_baseline(key, got, base)
    assert problem is None, problem
    if key in TARGETS:
        assert got["flight_time"] <= TARGETS[key], f"{key}: the issue's target"


def test_the_baseline_holds_generated_mazes():
    assert sum(k.startswith("lab_maze_seed") for k in BASELINE) >= 5


def test_the_baseline_covers_every_bundled_map():
    assert set(bundled_names()) <= set(BASELINE)


def test_the_empty_room_flies_the_line_between_its_closed_forms():
    """The empty room's flight-ready trajectory runs along the line from start to goal
    (L = 6 m, unit direction d), rest to rest. Along d the thrust ||a d + g e_z|| <= F
    allows a = -d_z g + sqrt(d_z^2 g^2 - g^2 + F^2). Its duration lies between two closed
    forms: the point mass's bang-bang 2 sqrt(L / a) below, and above the single
    minimum-snap piece L p(t / T), p(s) = 35 s^4 - 84 s^5 + 70 s^6 - 20 s^7, held to the
    thrust on the Bernstein coefficients of p'' on each half (``SUBDIVISIONS``; the largest
    is c = 10.5), T = sqrt(c L / a): the optimiser may only do better than one piece."""
    import numpy as np
    from quadlab.experiments.pipeline import AGGRESSIVE_LIMITS, make_trajectory
    from quadlab.maps import load_world
    from quadlab.trajopt.basis import control_point_matrix
    from quadlab.trajopt.spatiotemporal.lbfgs_backend import SUBDIVISIONS, TIGHTENING

    w = load_world("empty_room")
    d = w.goal - w.start
    length = float(np.linalg.norm(d))
    dz, g, F = d[2] / length, 9.81, AGGRESSIVE_LIMITS.thrust_accel
    p = np.array([0, 0, 0, 0, 35, -84, 70, -20], dtype=float)
    c = np.abs(control_point_matrix(7, 2, SUBDIVISIONS) @ p).max()
    assert c == pytest.approx(10.5, abs=1e-9)
    a = -dz * g + np.sqrt(dz**2 * g**2 - g**2 + F**2)
    a_tight = -dz * g + np.sqrt(dz**2 * g**2 - g**2 + (F * (1 - TIGHTENING)) ** 2)
    res = make_trajectory(w, "min-snap", optimize_time=True, trackable_by=SETUPS)
    T = res.trajectory.duration
    assert 2 * np.sqrt(length / a) < T <= np.sqrt(c * length / a_tight) * (1 + 1e-3)
    x = np.asarray(res.trajectory.evaluate(np.linspace(0.0, T, 400)))[:, :3] - w.start
    off = np.linalg.norm(x - np.outer(x @ d / length, d / length), axis=1)
    assert off.max() < 1e-3  # on the line (1 mm)
    got = fly_default("empty_room")
    assert got["duration"] == pytest.approx(T, rel=1e-9)
    assert got["path_length"] == pytest.approx(length, rel=1e-9)


@pytest.mark.parametrize("name", ["test_empty", "test_saw", "test_window_proj1_2"])
def test_course_rows_plan_no_longer_than_the_courses_expected_length(shared_map, name):
    """The default pipeline plans on a finer grid (0.11 m) than the course file and
    shortcuts the path, so its path is never longer than the course's reference length
    (``expected_path_length``, at the file's coarser grid) and never shorter than the
    straight line."""
    import numpy as np
    from quadlab.maps import load_world

    path = shared_map(f"{name}.json")
    expected = json.loads(path.read_text())["expected_path_length"]
    w = load_world(path)
    got = fly_default(str(path))
    assert got["success"]
    assert np.linalg.norm(w.goal - w.start) <= got["path_length"] <= expected * 1.001


def test_regression_rule():
    base = {"success": True, "flight_time": 2.0}
    assert (
        compare_to_baseline("m", {"success": True, "flight_time": 2.09, "reason": None}, base)
        is None
    )
    assert "over the baseline" in compare_to_baseline(
        "m", {"success": True, "flight_time": 2.11, "reason": None}, base
    )
    assert "now fails" in compare_to_baseline(
        "m", {"success": False, "flight_time": None, "reason": "collided"}, base
    )
    # the example: 0.37 m kept in the baseline, 0.26 m now (still above 0.25 m)
    base = {"success": True, "flight_time": 2.0, "min_clearance": 0.37}
    now = {"success": True, "flight_time": 2.0, "min_clearance": 0.26, "reason": None}
    assert "more than 2 cm below the baseline's 0.370 m" in compare_to_baseline("m", now, base)
    now["min_clearance"] = 0.355
    assert compare_to_baseline("m", now, base) is None
