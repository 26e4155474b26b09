"""Regression over maps: the default pipeline against tests/regression/baseline.json.

A map fails when it fails where the baseline succeeded or flies more than 5 % slower.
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
SLOW = {
    "test_over_under.json",
    "test_window.json",
    "test_window_2020_proj1_2.json",
    "test_window_proj1_2.json",
    "test_forest.json",
}


def _params():
    for key in sorted(BASELINE):
        marks = [pytest.mark.slow] if key in SLOW else []
        yield pytest.param(key, marks=marks, id=key)


@pytest.mark.parametrize("key", list(_params()))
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
