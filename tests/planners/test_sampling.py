"""OMPL planners: every planner under a fixed seed, margin kept, thin walls, time-outs."""

from __future__ import annotations

import numpy as np
import pytest
from quadlab.maps import load_world, world_from_dict
from quadlab.maps._clearance_kernel import point_clearance
from quadlab.planners import OMPL_PLANNERS, NoPathError, PlanningError, plan, sampling_plan
from quadlab.planners.sampling import THREADED

WORK = 50_000
"""State validity checks a planner may make (about 0.05-0.6 s here): a budget of work, so
the tests plan the same on a busy machine; the time limits beside it (30 s) are ceilings a
machine 50x slower would still not reach. PRM* (threaded) takes a time limit alone."""


def _budget(method: str) -> dict:
    return {"time_limit": 2.0} if method in THREADED else {"time_limit": 30.0, "max_checks": WORK}


@pytest.mark.parametrize("method", list(OMPL_PLANNERS))
def test_every_planner_on_the_bundled_maze_with_a_seed(method):
    w = load_world("lab_maze_3")
    r = plan(w, method=method, seed=11, **_budget(method))
    np.testing.assert_array_equal(r.path[0], w.start)
    np.testing.assert_array_equal(r.path[-1], w.goal)
    assert w.path_clearance(r.path) >= 0.25
    # the maze forces a detour: A* with line-of-sight shortcuts, taut within the 0.11 m
    # grid's corridor, is 7.69 m; the optimising planners come within 1.2 % below it (7.60 m),
    # RRT-Connect (not optimising) 14 % above. Shorter than 0.97x would cut a corner the
    # margin forbids, longer than 1.2x is a wandering path
    ref = plan(w, shortcut=True).length
    assert 0.97 * ref < r.length < 1.2 * ref
    assert r.expanded is None and r.info["seed"] == 11
    if method not in THREADED:  # it stopped on the work budget, not the clock
        assert r.info["checks"] <= 1.2 * WORK  # checked between iterations: ~10 % over


def test_seeded_rrtconnect_is_reproducible():
    w = load_world("lab_maze_2")
    a = sampling_plan(w, method="rrtconnect", seed=5, simplify=False)
    b = sampling_plan(w, method="rrtconnect", seed=5, simplify=False)
    np.testing.assert_array_equal(a.path, b.path)


@pytest.mark.parametrize("method", ["rrtstar", "bitstar"])
def test_a_seeded_anytime_planner_under_a_work_budget_is_reproducible(method):
    # anytime planners refine for as long as they may: under a time limit their answer
    # depends on the machine's load, under a budget of validity checks it does not
    w = load_world("lab_maze_2")
    a = sampling_plan(w, method=method, seed=5, time_limit=30.0, max_checks=WORK)
    b = sampling_plan(w, method=method, seed=5, time_limit=30.0, max_checks=WORK)
    np.testing.assert_array_equal(a.path, b.path)
    assert a.info["checks"] == b.info["checks"]


def test_motions_never_cross_a_2cm_wall():
    w = world_from_dict(
        {
            "bounds": {"extents": [0, 4, 0, 4, 0, 2]},
            "blocks": [{"extents": [2.0, 2.02, 0.0, 3.2, 0.0, 2.0]}],
            "start": [1.0, 1.0, 1.0],
            "goal": [3.0, 1.0, 1.0],
        }
    )
    for method in ("rrtconnect", "bitstar"):
        r = sampling_plan(w, method=method, margin=0.1, time_limit=30.0, max_checks=WORK)
        assert w.path_clearance(r.path) >= 0.1
        assert np.max(r.path[:, 1]) > 3.2  # it went around the wall's end


def test_no_solution_in_time_is_no_path(shared_map):
    w = load_world(shared_map("test_impossible.json"))
    with pytest.raises(NoPathError, match="time limit") as info:
        sampling_plan(w, method="rrtconnect", margin=0.1, time_limit=0.2)
    assert info.value.reason == "timeout"


def test_bad_sampling_input():
    w = load_world("lab_maze_1")
    with pytest.raises(PlanningError, match="unknown"):
        sampling_plan(w, method="lazyprmstar")
    with pytest.raises(PlanningError, match="time_limit"):
        sampling_plan(w, time_limit=0.0)
    with pytest.raises(PlanningError, match="step"):
        sampling_plan(w, step=0.0)
    with pytest.raises(PlanningError, match="max_checks must be an integer >= 1"):
        sampling_plan(w, max_checks=0)
    with pytest.raises(PlanningError, match="max_checks: prmstar grows its roadmap"):
        sampling_plan(w, method="prmstar", max_checks=1000)
    with pytest.raises(PlanningError, match="inside an obstacle"):
        sampling_plan(w, start=[-1.05, -1.7, 0.3])


def test_validity_kernel_matches_exact_clearance():
    w = load_world("lab_maze_1")
    rng = np.random.default_rng(3)
    pts = w.lower + rng.random((500, 3)) * w.size
    # points_clearance runs the same kernel; the segment closed form (numpy) at zero length
    # is an independent reference
    exact = w.segment_clearance(pts, pts)
    fast = np.array([point_clearance(*p, w.obstacles) for p in pts])
    np.testing.assert_allclose(fast, exact, atol=1e-12)
