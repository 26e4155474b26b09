"""Regression over maps: the default pipeline against tests/regression/baseline.json.

A map fails when it fails where the baseline succeeded, flies more than 5 % slower, or keeps
more than 2 cm less clearance. A few rows are anchored to figures derived independently of
the baseline: the empty room's duration to the closed form of a rest-to-rest minimum-snap
line at the thrust limit, and the course maps' planned lengths to the course's own
expected path lengths.
Updating the baseline is a deliberate, reviewed change:
``python -m quadlab.experiments.regression --update tests/regression/baseline.json MAP...``.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from quadlab.experiments.regression import compare_to_baseline, fly_default
from quadlab.maps import bundled_names

BASELINE = json.loads((Path(__file__).parent / "baseline.json").read_text())


# every map runs in the quick subset too (the largest, test_over_under and test_forest,
# take about half a second each)
@pytest.mark.parametrize("key", sorted(BASELINE))
def test_no_regression(key, shared_map):
    source = key if key in bundled_names() else str(shared_map(key))
    got = fly_default(source)
    assert got["success"], f"{key}: {got['reason']}"
    if got["min_clearance"] is not None:
        assert got["min_clearance"] >= got["margin"]
    problem = compare_to_baseline(key, got, BASELINE[key])
    assert problem is None, problem


def test_the_baseline_covers_every_bundled_map():
    assert set(bundled_names()) <= set(BASELINE)


def test_the_empty_room_flies_the_closed_form_line():
    """The empty room's trajectory is one rest-to-rest minimum-snap piece along the line
    from start to goal, scaled until its thrust reaches the limit. Its position is
    L p(t / T) with p(s) = 35 s^4 - 84 s^5 + 70 s^6 - 20 s^7, whose |p''| peaks at c = 7.513;
    the thrust ||a d + g e_z|| <= F along the unit direction d peaks where the acceleration
    does, at a = -d_z g + sqrt(d_z^2 g^2 - g^2 + F^2), so T = sqrt(c L / a)."""
    import numpy as np
    from quadlab.experiments.pipeline import AGGRESSIVE_LIMITS
    from quadlab.maps import load_world

    w = load_world("empty_room")
    d = w.goal - w.start
    length = float(np.linalg.norm(d))
    dz, g, F = d[2] / length, 9.81, AGGRESSIVE_LIMITS.thrust_accel
    s = np.linspace(0.0, 1.0, 200001)
    c = np.abs(420 * s**2 - 1680 * s**3 + 2100 * s**4 - 840 * s**5).max()
    a = -dz * g + np.sqrt(dz**2 * g**2 - g**2 + F**2)
    got = fly_default("empty_room")
    assert got["duration"] == pytest.approx(np.sqrt(c * length / a), rel=5e-3)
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
