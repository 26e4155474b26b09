"""The wide-berth cost: paths keep the preferred clearance where the map has room."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from quadlab.maps import OccupancyGrid, load_world, world_from_dict
from quadlab.maps.clearance import segments_clearance
from quadlab.planners import PlanningError, grid_search, plan
from quadlab.planners.shortcut import shortcut_path
from quadlab.planners.wide_berth import clearance_deficit

# a 1.2 m wide corridor along x between two walls (y < 0.25 and y > 1.45), endpoints 0.3 m
# from the lower wall: the shortest path runs straight along y = 0.55
CORRIDOR = {
    "bounds": {"extents": [0.0, 4.0, 0.0, 1.7, 0.0, 1.0]},
    "blocks": [
        {"extents": [0.0, 4.0, 0.0, 0.25, 0.0, 1.0]},
        {"extents": [0.0, 4.0, 1.45, 1.7, 0.0, 1.0]},
    ],
    "start": [0.3, 0.55, 0.5],
    "goal": [3.7, 0.55, 0.5],
}


@pytest.fixture(scope="module")
def corridor():
    return world_from_dict(CORRIDOR)


def test_clearance_deficit_is_exact():
    w = world_from_dict(
        {"bounds": {"extents": [0, 3, 0, 3, 0, 3]}, "blocks": [{"extents": [1, 2, 1, 2, 0, 1]}]}
    )
    g = OccupancyGrid.build(w, 0.25, 0.0)
    d = clearance_deficit(g, 0.6)
    c = (np.arange(12) + 0.5) * 0.25
    x, y, z = np.meshgrid(c, c, c, indexing="ij")
    gap = np.stack(
        [np.maximum(np.maximum(1 - v, v - 2), 0) for v in (x, y)]
        + [np.maximum(np.maximum(0 - z, z - 1), 0)]
    )
    dist = np.linalg.norm(gap, axis=0)
    outside = dist > 0
    np.testing.assert_allclose(d[outside], np.maximum(0.6 - dist[outside], 0.0), atol=1e-12)
    assert np.all(d[~outside] >= 0.6)  # inside the box (occupied anyway): at least the berth
    assert d[8, 6, 2] == pytest.approx(0.6 - 0.125)  # centre (2.125, 1.625, 0.625)
    assert d[0, 0, 0] == 0.0


def test_wide_berth_path_takes_the_middle_of_the_corridor(corridor):
    w = corridor
    short = grid_search(w, resolution=0.1)
    a = grid_search(w, resolution=0.1, clearance_weight=10.0, preferred_clearance=0.6)
    d = grid_search(
        w, method="dijkstra", resolution=0.1, clearance_weight=10.0, preferred_clearance=0.6
    )
    assert a.cost == pytest.approx(d.cost, rel=1e-9)  # A* stays optimal with the extra cost
    assert a.cost > a.length > short.length
    mid = lambda r: r.path[np.argmin(np.abs(r.path[:, 0] - 2.0))]  # noqa: E731
    assert w.clearance(mid(short)) <= 0.4 + 1e-9  # next to the lower wall
    # the corridor's middle (y = 0.85) has 0.6 m; the path gets there to within a voxel
    assert w.clearance(mid(a)) >= 0.6 - 0.1
    assert w.path_clearance(a.path) >= 0.25


def test_the_shortcut_keeps_the_berth(corridor):
    w = corridor
    dense = grid_search(w, resolution=0.1, clearance_weight=10.0, preferred_clearance=0.6).path
    plain = shortcut_path(w, dense, 0.25)
    kept = shortcut_path(w, dense, 0.25, preferred_clearance=0.6, slack=0.05)
    assert len(plain) == 2  # line of sight from start to goal: the berth is lost
    seg = segments_clearance(kept[:-1], kept[1:], w.obstacles)
    dense_seg = segments_clearance(dense[:-1], dense[1:], w.obstacles)
    # every kept segment keeps min(preferred, the berth of the dense path it replaces) - slack
    idx = [int(np.nonzero((dense == p).all(axis=1))[0][0]) for p in kept]
    for k, (i, j) in enumerate(itertools.pairwise(idx)):
        assert seg[k] >= min(0.6, dense_seg[i:j].min()) - 0.05 - 1e-12
    assert np.median(w.clearance(_densify(kept))) >= 0.5


def test_plan_applies_the_berth_to_its_shortcut(corridor):
    r = plan(corridor, resolution=0.1, shortcut=True, clearance_weight=10.0)
    assert len(r.path) > 2 and np.median(corridor.clearance(_densify(r.path))) >= 0.5
    assert r.min_clearance >= 0.25


def test_lab_leg_keeps_clear_where_it_can():
    w = load_world("lab_maze_1")
    short = plan(w, shortcut=True)
    wide = plan(w, shortcut=True, clearance_weight=3.0, preferred_clearance=0.5)
    assert wide.min_clearance >= 0.25
    assert np.mean(w.clearance(_densify(wide.path))) > np.mean(w.clearance(_densify(short.path)))
    assert wide.length < 1.3 * short.length


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"clearance_weight": -1.0}, "clearance_weight"),
        ({"clearance_weight": float("inf")}, "clearance_weight"),
        ({"preferred_clearance": float("nan")}, "preferred_clearance"),
        ({"method": "rrtconnect", "clearance_weight": 1.0}, "grid methods"),
    ],
)
def test_bad_settings_are_refused(corridor, kwargs, words):
    with pytest.raises(PlanningError, match=words):
        plan(corridor, **kwargs)


def _densify(path: np.ndarray, step: float = 0.02) -> np.ndarray:
    pts = [path[0]]
    for a, b in itertools.pairwise(path):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / step)))
        pts.extend(a + (b - a) * (np.arange(1, n + 1) / n)[:, None])
    return np.asarray(pts)
