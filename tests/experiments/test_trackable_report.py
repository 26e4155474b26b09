"""``python -m quadlab.experiments.trackable_report``: the issue's table, one map."""

from __future__ import annotations

import json

import pytest


@pytest.mark.slow
def test_trackable_report_row(tmp_path, capsys):
    from quadlab.experiments.trackable_report import main

    out = tmp_path / "rows.json"
    main(["lab_maze_1", "--json", str(out)])
    (row,) = json.loads(out.read_text())
    assert "lab_maze_1" in capsys.readouterr().out
    base = row["baseline"]
    assert base["status"] == "completed" and base["safe_margin"] == 0.25
    assert base["safe_flight_time"] == base["flight_time"]
    # wiring: the speed-up is the baseline's flight over quadlab's, both flown here
    assert row["speedup"] == pytest.approx(
        base["flight_time"] / row["quadlab"]["flight_time"], rel=1e-12
    )
    # the bars: 2.5x the report's settings and 1.5x the bound along the path
    assert row["speedup"] >= 2.5 and 1.0 < row["flight_over_bound"] <= 1.5
    assert row["quadlab"]["min_clearance"] >= 0.25
    assert row["rotorpy"]["min_clearance"] >= 0.25 and row["rotorpy"]["inside_bounds"]
