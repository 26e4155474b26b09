"""Grid A* and Dijkstra: optimal costs agree, paths keep the margin, bad input is refused."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from quadlab.maps import bundled_names, load_world, world_from_dict
from quadlab.planners import NoPathError, PlanningError, grid_search, plan
from quadlab.planners.altitude import height_above_support


def _both(world, **kw):
    a = grid_search(world, method="astar", **kw)
    d = grid_search(world, method="dijkstra", **kw)
    return a, d


def _assert_valid(world, r, start, goal, margin):
    np.testing.assert_array_equal(r.path[0], start)
    np.testing.assert_array_equal(r.path[-1], goal)
    assert r.length == pytest.approx(
        np.linalg.norm(np.diff(r.path, axis=0), axis=1).sum(), rel=1e-12
    )
    assert world.path_clearance(r.path) >= margin
    assert r.min_clearance == pytest.approx(world.path_clearance(r.path), abs=1e-12)


@pytest.mark.parametrize("name", bundled_names())
def test_astar_equals_dijkstra_on_bundled_maps(name):
    w = load_world(name)
    a, d = _both(w)
    assert a.cost == pytest.approx(d.cost, rel=1e-9)
    assert a.expanded <= d.expanded
    for r in (a, d):
        _assert_valid(w, r, w.start, w.goal, 0.25)


def test_astar_equals_dijkstra_on_shared_maps(shared_route_path):
    w = load_world(shared_route_path)
    try:
        a = grid_search(w, method="astar")
    except NoPathError:
        with pytest.raises(NoPathError):
            grid_search(w, method="dijkstra")
        return
    d = grid_search(w, method="dijkstra")
    assert a.cost == pytest.approx(d.cost, rel=1e-9)
    assert a.expanded <= d.expanded
    _assert_valid(w, a, w.start, w.goal, 0.25)


def test_optimal_length_in_an_empty_room():
    w = load_world("empty_room")  # [0.5, 0.5, 0.5] -> [4.5, 4.5, 2.5]
    r = grid_search(w)
    # start and goal snap to voxels (4, 4, 4) and (40, 40, 22): 18 diagonal-3 and 18
    # diagonal-2 steps of 0.11 m between centres, plus the two joins of 0.005 * sqrt(3) and
    # sqrt(0.045^2 * 2 + 0.025^2)
    grid = 0.11 * 18 * (np.sqrt(3) + np.sqrt(2))
    joins = 0.005 * np.sqrt(3) + np.sqrt(2 * 0.045**2 + 0.025**2)
    assert r.cost == pytest.approx(grid + joins, abs=1e-9)
    assert r.info["start_voxel"] == [4, 4, 4] and r.info["goal_voxel"] == [40, 40, 22]


def test_test_maze_reference_figures(shared_map):
    w = load_world(shared_map("test_maze.json"))
    r = plan(w)
    assert r.length == pytest.approx(12.2512, abs=1e-3)
    assert r.expanded == 13036
    s = plan(w, shortcut=True)
    assert s.length < 11.45 and len(s.path) <= 8
    assert w.path_clearance(s.path) >= 0.25


def test_unreachable_goal_is_no_path(shared_map):
    w = load_world(shared_map("test_impossible.json"))
    for method in ("astar", "dijkstra"):
        with pytest.raises(NoPathError, match="no path") as info:
            grid_search(w, method=method, margin=0.1)
        assert info.value.reason == "unreachable"


def test_hurdle_only_with_a_reduced_margin():
    w = load_world("lab_maze_3")

    def through(path):
        return bool(
            np.any((np.abs(path[:, 0] - 1.42) < 0.06) & (path[:, 1] > -1.2) & (path[:, 1] < -0.4))
        )

    normal, reduced = grid_search(w, margin=0.25), grid_search(w, margin=0.12)
    assert not through(normal.path) and through(reduced.path)
    assert reduced.length < 0.7 * normal.length


def test_start_on_the_bounds_corner(shared_map):
    w = load_world(shared_map("student/test_switchback__TSUITUENYUE_proj1_3.json"))
    r = grid_search(w, resolution=0.25)
    np.testing.assert_array_equal(r.path[0], [0.0, 0.0, 0.0])
    assert w.path_clearance(r.path) >= 0.25


def test_low_altitude_cost_keeps_the_flight_low():
    w = load_world("window_wall")
    flat = grid_search(w)
    low_a, low_d = _both(w, altitude_weight=2.0)
    assert low_a.cost == pytest.approx(low_d.cost, rel=1e-9)
    assert low_a.cost > low_a.length  # the altitude term is paid
    mean_z = lambda p: np.mean(p[:, 2])  # noqa: E731
    assert mean_z(low_a.path) < mean_z(flat.path) - 0.2
    assert w.path_clearance(low_a.path) >= 0.25


def test_height_above_support_counts_from_box_tops():
    w = world_from_dict(
        {"bounds": {"extents": [0, 2, 0, 2, 0, 2]}, "blocks": [{"extents": [0, 1, 0, 2, 0, 0.5]}]}
    )
    from quadlab.maps import OccupancyGrid

    h = height_above_support(OccupancyGrid.build(w, 0.25, 0.0))
    assert h[0, 0, 3] == pytest.approx(0.875 - 0.5)  # over the box
    assert h[6, 0, 3] == pytest.approx(0.875)  # over the floor


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"resolution": 0.0}, "resolution"),
        ({"resolution": -0.1}, "resolution"),
        ({"resolution": 1e-4}, "voxels, more than"),
        ({"margin": -0.1}, "margin"),
        ({"margin": float("nan")}, "margin"),
        ({"start": [5.0, 0.0, 1.0]}, "outside the bounds"),
        ({"start": [-1.05, -1.7, 0.3]}, "inside an obstacle"),
        ({"start": [-1.05, -1.3, 0.3]}, "clearance"),
        ({"start": [np.nan, 0.0, 1.0]}, "finite"),
        ({"method": "bfs"}, "unknown"),
        ({"altitude_weight": -1.0}, "altitude_weight"),
    ],
)
def test_bad_input_is_a_clear_error(kwargs, words):
    w = load_world("lab_maze_1").with_endpoints(None, None)
    args = {"start": None, **kwargs}
    with pytest.raises(PlanningError, match=words):
        grid_search(w, **args)


def test_endpoint_error_names_point_clearance_and_margin():
    w = load_world("lab_maze_1")
    with pytest.raises(PlanningError) as info:
        grid_search(w, start=[-1.05, -1.3, 0.3])
    msg = str(info.value)
    assert "[-1.05, -1.3, 0.3]" in msg and "margin 0.25" in msg and "clearance 0.150" in msg


@st.composite
def random_worlds(draw):
    n = draw(st.integers(0, 6))
    blocks = []
    for _ in range(n):
        x, y = draw(st.floats(0, 3.5)), draw(st.floats(0, 3.5))
        sx, sy, sz = (
            draw(st.floats(0.02, 1.5)),
            draw(st.floats(0.02, 1.5)),
            draw(st.floats(0.1, 2.0)),
        )
        blocks.append({"extents": [x, x + sx, y, y + sy, 0.0, sz]})
    return world_from_dict(
        {
            "bounds": {"extents": [0, 4, 0, 4, 0, 2]},
            "blocks": blocks,
            "start": [0.3, 0.3, 1.0],
            "goal": [3.7, 3.7, 1.0],
        }
    )


@settings(max_examples=40, deadline=None)
@given(random_worlds(), st.sampled_from([0.1, 0.2]), st.sampled_from([0.0, 0.1, 0.25]))
def test_random_worlds_paths_keep_margin_and_methods_agree(world, res, margin):
    # examples without a path (both methods must agree on that) or with an endpoint too
    # close to a block are discarded with assume(): if the search refused every example,
    # hypothesis would find none to keep and fail the test (Unsatisfiable)
    try:
        a = grid_search(world, resolution=res, margin=margin)
    except NoPathError:
        with pytest.raises(NoPathError):
            grid_search(world, method="dijkstra", resolution=res, margin=margin)
        assume(False)
    except PlanningError:
        assume(False)  # start or goal inside an obstacle or too close to one for the grid
    d = grid_search(world, method="dijkstra", resolution=res, margin=margin)
    assert a.cost == pytest.approx(d.cost, rel=1e-9)
    assert world.path_clearance(a.path) >= margin
    assert world.path_clearance(d.path) >= margin


@pytest.mark.parametrize(
    "name",
    ["test_empty", "test_forest", "test_saw", "test_window_2020_proj1_2", "test_window_proj1_2"],
)
def test_astar_matches_the_courses_own_expected_path_length(shared_map, name):
    """The course files carry the length of their reference solution's path at the file's
    resolution and margin (``expected_path_length``). quadlab's A* at the same settings
    comes within 2 %: both are 26-connected searches on the same grid, but quadlab judges a
    voxel free by the exact clearance of its centre and joins the exact start and goal to
    the grid, where the course's reference inflates the boxes over whole voxels and uses
    voxel centres, which moves a path by less than a voxel per passage (measured: 7.878 vs
    7.88, 20.484 vs 20.63, 11.451 vs 11.53, 31.389 vs 30.92 m)."""
    import json

    path = shared_map(f"{name}.json")
    doc = json.loads(path.read_text())
    w = load_world(path)
    r = grid_search(w, resolution=doc["resolution"], margin=doc["margin"])
    assert r.length == pytest.approx(doc["expected_path_length"], rel=0.02)
    assert w.path_clearance(r.path) >= doc["margin"]
