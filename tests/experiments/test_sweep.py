"""Sweeps: config checks, local runs, resume, and the same results on a Dask cluster."""

from __future__ import annotations

import json

import pytest
from quadlab.experiments.cli import main
from quadlab.experiments.sweep import SweepConfigError, best_point, parse_config, run_sweep

SMALL = {
    "name": "small",
    "maps": ["lab_maze_1", "lab_maze_2"],
    "grid": {"thrust_fraction": [0.6, 0.8], "seed": [0, 1]},
    "disturbances": {"gust_std": 0.2, "position_noise": 0.001},
    "jobs": 2,
}


def _strip(rows):
    return sorted(
        (r["map"], json.dumps(r["point"], sort_keys=True), r["success"], r["flight_time"])
        for r in rows
    )


def test_local_sweep_resumes_and_finds_the_best_set(tmp_path):
    cfg = parse_config(SMALL)
    rows = run_sweep(cfg, tmp_path)
    assert len(rows) == 8 and all(r["success"] for r in rows)
    best = best_point(rows, cfg.maps)
    assert best["params"]["thrust_fraction"] == 0.8 and best["min_clearance"] >= 0.25
    seen = []
    again = run_sweep(cfg, tmp_path, progress=seen.append)
    assert seen == [] and _strip(again) == _strip(rows)
    # the same seed gives the same flight; another seed another one
    by = {
        (r["map"], r["point"]["thrust_fraction"], r["point"]["seed"]): r["flight_time"]
        for r in rows
    }
    assert by[("lab_maze_1", 0.8, 0)] != by[("lab_maze_1", 0.8, 1)]


@pytest.mark.slow
def test_dask_cluster_gives_the_same_rows(tmp_path):
    import distributed

    local = run_sweep(parse_config(SMALL), tmp_path / "local")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        cfg = parse_config({**SMALL, "engine": "dask", "scheduler": cluster.scheduler_address})
        remote = run_sweep(cfg, tmp_path / "dask")
    assert _strip(remote) == _strip(local)


@pytest.mark.parametrize(
    ("doc", "words"),
    [
        ({**SMALL, "grdi": {}}, "grdi: unknown key (did you mean 'grid'?)"),
        ({**SMALL, "grid": {"margn": [0.3]}}, "grid.margn: unknown key (did you mean 'margin'?)"),
        ({**SMALL, "grid": {"margin": "0.3"}}, "grid.margin: expected a non-empty list"),
        ({**SMALL, "maps": []}, "maps: expected a non-empty list"),
        ({**SMALL, "engine": "dask"}, "scheduler: engine 'dask' needs"),
        ({**SMALL, "planner": "warp"}, "planner: unknown planner"),
        ({**SMALL, "disturbances": {"gusts": 1}}, "disturbances.gusts: unknown key"),
    ],
)
def test_config_typos_are_named(doc, words):
    with pytest.raises(SweepConfigError) as info:
        parse_config(doc, "cfg.json")
    assert words in str(info.value) and str(info.value).startswith("cfg.json")


def test_sweep_cli(tmp_path, capsys):
    cfg = tmp_path / "sweep.json"
    cfg.write_text(json.dumps({**SMALL, "grid": {"seed": [0]}, "maps": ["lab_maze_1"]}))
    assert main(["sweep", str(cfg), "--out", str(tmp_path / "out")]) == 0
    assert "best single set" in capsys.readouterr().out
    cfg.write_text(json.dumps({**SMALL, "gird": {}}))
    assert main(["sweep", str(cfg), "--out", str(tmp_path / "out2")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "gird" in err


@pytest.mark.parametrize("margin", [0.12, 0.30])
def test_a_sweep_point_is_flown_at_its_own_margin(margin):
    from quadlab.experiments.sweep import DEFAULTS, run_point

    job = {
        "map": "lab_maze_3" if margin < 0.25 else "lab_maze_1",
        "planner": "astar",
        "trajectory": "constant-velocity",
        "disturbances": {},
        "point": {**DEFAULTS, "margin": margin},
    }
    row = run_point(job)
    assert row["success"], row["reason"]  # lab_maze_3 at 0.12 m was "collided" before
    assert row["min_clearance"] >= margin
    if margin < 0.25:
        assert row["min_clearance"] < 0.25  # it did pass inside the old fixed radius
