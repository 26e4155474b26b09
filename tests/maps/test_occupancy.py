"""Occupancy grids: the margin rule, conventions and limits."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from quadlab.maps import MapError, OccupancyGrid, load_world, world_from_dict
from quadlab.maps.clearance import points_clearance, segments_clearance


@st.composite
def box_worlds(draw):
    n = draw(st.integers(1, 4))
    blocks = []
    for _ in range(n):
        c = [draw(st.floats(0.0, 3.0)) for _ in range(3)]
        s = [draw(st.floats(0.0, 1.0)) for _ in range(3)]
        blocks.append({"extents": [c[0], c[0] + s[0], c[1], c[1] + s[1], c[2], c[2] + s[2]]})
    return world_from_dict({"bounds": {"extents": [0, 3, 0, 3, 0, 2]}, "blocks": blocks})


@settings(max_examples=60, deadline=None)
@given(box_worlds(), st.floats(0.05, 0.4), st.floats(0.0, 0.4))
def test_free_voxels_keep_the_margin(world, res, margin):
    g = OccupancyGrid.build(world, res, margin)
    free = np.argwhere(~g.occupied)
    if len(free) == 0:
        return
    centres = g.index_to_metric(free)
    # no free voxel has its centre within the margin (its whole cube keeps it, in fact)
    assert np.all(points_clearance(centres, world.obstacles) > margin)
    # every move between free 26-neighbours keeps the margin exactly
    rng = np.random.default_rng(0)
    pick = free[rng.choice(len(free), min(len(free), 300), replace=False)]
    for off in itertools.product((-1, 0, 1), repeat=3):
        nb = pick + np.array(off)
        ok = g.is_free(nb)
        if ok.any():
            clr = segments_clearance(
                g.index_to_metric(pick[ok]), g.index_to_metric(nb[ok]), world.obstacles
            )
            assert np.all(clr > margin)


def test_conventions_and_shape():
    w = load_world("empty_room")
    g = OccupancyGrid.build(w, 0.11, 0.25)
    assert g.shape == (46, 46, 28)  # ceil(5 / 0.11), ceil(3 / 0.11)
    np.testing.assert_allclose(g.index_to_metric([0, 0, 0]), [0.055, 0.055, 0.055])
    np.testing.assert_array_equal(g.metric_to_index([4.99, 0.11, 0.0]), [45, 1, 0])
    # the last layers' centres (x, y = 5.005 > 5, z = 3.025 > 3) are outside the bounds
    assert g.occupied[-1].all() and g.occupied[:, -1].all() and g.occupied[:, :, -1].all()
    assert not g.occupied[:-1, :-1, :-1].any()
    assert not g.is_free([-1, 0, 0]) and g.is_free([0, 0, 0])


def test_per_axis_resolution():
    g = OccupancyGrid.build(load_world("empty_room"), [0.5, 0.25, 1.0], 0.0)
    assert g.shape == (10, 20, 3)


def test_thin_wall_is_never_free():
    w = world_from_dict(
        {"bounds": {"extents": [0, 2, 0, 2, 0, 1]}, "blocks": [{"extents": [1, 1.02, 0, 2, 0, 1]}]}
    )
    for res in (0.11, 0.3, 0.5):
        g = OccupancyGrid.build(w, res, 0.0)
        # some voxel in every (y, z) column is occupied: the wall cannot be crossed
        assert g.occupied.any(axis=0).all()


def test_bad_resolution_and_margin_fail_before_allocating():
    w = load_world("lab_maze_1")
    with pytest.raises(MapError, match="resolution"):
        OccupancyGrid.build(w, 0.0, 0.25)
    with pytest.raises(MapError, match="voxels, more than"):
        OccupancyGrid.build(w, 1e-4, 0.25)
    with pytest.raises(MapError, match="margin"):
        OccupancyGrid.build(w, 0.1, -0.1)
    with pytest.raises(MapError, match="margin"):
        OccupancyGrid.build(w, 0.1, float("nan"))


def test_lab_maze_hurdle_opens_only_for_a_smaller_margin():
    w = load_world("lab_maze_3")
    x_wall = np.array([1.42, -0.8, 0.74])  # centre of the hurdle's opening
    for margin, passable in ((0.25, False), (0.2, False), (0.12, True)):
        g = OccupancyGrid.build(w, 0.11, margin)
        i = g.metric_to_index(x_wall)
        column = g.occupied[i[0], :, :]
        lo, hi = g.metric_to_index([1.42, -1.2, 0.5]), g.metric_to_index([1.42, -0.4, 0.98])
        opening = column[lo[1] : hi[1] + 1, lo[2] : hi[2] + 1]
        assert (not opening.all()) == passable, margin
