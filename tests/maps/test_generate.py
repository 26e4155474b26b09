"""The seeded lab-like maze generator: its promises, checked exactly on many seeds."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from quadlab.maps import MapError
from quadlab.maps.clearance import segments_clearance
from quadlab.maps.generate import END_CLEARANCE, ROOM, ROUTE_CLEARANCE, lab_maze


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 10_000))
def test_every_maze_keeps_its_promises(seed):
    w = lab_maze(seed)
    np.testing.assert_array_equal(w.bounds, ROOM)
    assert np.ptp(ROOM[0:2]) == pytest.approx(5.7) and np.ptp(ROOM[2:4]) == pytest.approx(4.35)
    route = np.array(w.extras["route"])
    np.testing.assert_allclose(route[0], w.start, atol=1e-6)
    np.testing.assert_allclose(route[-1], w.goal, atol=1e-6)
    # start and goal over a metre high, 3 m or more apart, the straight line blocked
    assert w.start[2] >= 1.0 and w.goal[2] >= 1.0
    assert np.linalg.norm(w.goal - w.start) >= 3.0
    assert segments_clearance(w.start[None], w.goal[None], w.obstacles).min() < 0
    # the route keeps 0.3 m from every obstacle (exact segment distance, so no thin wall is
    # stepped over) and stays in the room; the endpoints have 0.45 m
    clear = segments_clearance(route[:-1], route[1:], w.obstacles)
    assert clear.min() >= ROUTE_CLEARANCE - 1e-6
    assert np.all(w.clearance(route[[0, -1]]) >= END_CLEARANCE - 1e-6)
    assert np.all(w.contains(route))
    assert np.all(w.blocks[:, 0::2] >= ROOM[0::2] - 1e-9)
    assert np.all(w.blocks[:, 1::2] <= ROOM[1::2] + 1e-9)


def test_the_same_seed_gives_the_same_maze_and_others_differ():
    a, b, c = lab_maze(7), lab_maze(7), lab_maze(8)
    np.testing.assert_array_equal(a.blocks, b.blocks)
    np.testing.assert_array_equal(a.start, b.start)
    assert a.blocks.shape != c.blocks.shape or not np.array_equal(a.blocks, c.blocks)


def test_mazes_hold_the_lab_s_kinds_of_obstacle():
    # over 20 seeds: thin walls (2 cm), partial-height ones, and floor boxes all occur
    blocks = np.vstack([lab_maze(s).blocks for s in range(20)])
    size = blocks[:, 1::2] - blocks[:, 0::2]
    thin = np.min(size[:, :2], axis=1) <= 0.0201
    assert thin.sum() >= 40
    assert np.any(thin & (blocks[:, 5] < ROOM[5] - 0.1) & (blocks[:, 4] == 0.0))
    assert np.any(~thin & (blocks[:, 4] == 0.0))  # floor boxes
    assert np.any(blocks[:, 4] > 0.3)  # bars of hurdles and windows


@pytest.mark.parametrize("bad", [-1, 1.5, "3"])
def test_bad_seeds_are_named(bad):
    with pytest.raises(MapError, match="seed must be an integer"):
        lab_maze(bad)
