"""Safe flight corridors: a box never contains an obstacle (nor comes within the margin)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from quadlab.maps import World, load_world, world_from_dict
from quadlab.planners import NoPathError, PlanningError, plan
from quadlab.trajopt import TrajoptError
from quadlab.trajopt.corridor import box_distance, build_corridor, grow_box, grow_corridor, is_free


@st.composite
def box_worlds(draw):
    n = draw(st.integers(1, 6))
    blocks = []
    for _ in range(n):
        x, y, z = draw(st.floats(0, 3.5)), draw(st.floats(0, 3.5)), draw(st.floats(0, 1.5))
        sx, sy, sz = (
            draw(st.floats(0.02, 1.5)),
            draw(st.floats(0.02, 1.5)),
            draw(st.floats(0.02, 2.0)),
        )
        blocks.append({"extents": [x, x + sx, y, y + sy, z, z + sz]})
    return world_from_dict(
        {
            "bounds": {"extents": [0, 4, 0, 4, 0, 2]},
            "blocks": blocks,
            "start": [0.2, 0.2, 1.0],
            "goal": [3.8, 3.8, 1.0],
        }
    )


def _corner_clearance(box, world):
    """Exact clearance of the box's 8 corners and centre (a box point nearest an obstacle
    need not be a corner, so this only complements the exact box distance)."""
    c = np.array(
        [[x, y, z] for x in box[0:2] for y in box[2:4] for z in box[4:6]]
        + [0.5 * (box[0::2] + box[1::2])]
    )
    return world.clearance(c).min()


@settings(max_examples=60, deadline=None)
@given(box_worlds(), st.sampled_from([0.1, 0.25]))
def test_a_corridor_never_contains_an_obstacle(world, margin):
    # worlds without a path, and corridors refused with a clear error, are discarded with
    # assume() (a wrong box is never allowed): if every example were refused, hypothesis
    # would keep none and fail the test (Unsatisfiable)
    try:
        path = plan(world, resolution=0.2, margin=margin + 0.02, shortcut=True).path
    except (NoPathError, PlanningError):
        assume(False)
    try:
        pts, boxes = build_corridor(world, path, margin)
    except TrajoptError:
        assume(False)
    assert len(boxes) == len(pts) - 1
    for a, b, box in zip(pts[:-1], pts[1:], boxes, strict=True):
        assert is_free(box, world, margin)
        assert box_distance(box, world.obstacles).min() >= margin - 1e-9
        for p in (a, b):  # the box holds its segment
            assert np.all(p >= box[0::2] - 1e-12) and np.all(p <= box[1::2] + 1e-12)
        assert _corner_clearance(box, world) >= margin - 1e-9
        # and no obstacle corner lies inside it
        for o in world.obstacles:
            corners = np.array([[x, y, z] for x in o[0:2] for y in o[2:4] for z in o[4:6]])
            inside = np.all((corners >= box[0::2]) & (corners <= box[1::2]), axis=1)
            assert not inside.any()


def test_growth_is_exact_against_a_wall():
    w = world_from_dict(
        {"bounds": {"extents": [0, 4, 0, 4, 0, 2]}, "blocks": [{"extents": [2.0, 2.1, 0, 4, 0, 2]}]}
    )
    grown = grow_box(np.array([0.5, 0.6, 1.0, 1.1, 0.5, 0.6]), w, 0.25, max_grow=5.0)
    assert grown[1] == pytest.approx(1.75, abs=1e-6)  # stops 0.25 m before the wall
    assert grown[0] == pytest.approx(0.0, abs=1e-8) and grown[3] == pytest.approx(4.0, abs=1e-8)


def test_the_hurdle_window_gets_a_corridor_only_with_a_small_margin():
    w = load_world("lab_maze_3")
    path = plan(w, margin=0.14, shortcut=True).path
    _, boxes = build_corridor(w, path, 0.12)
    through = [b for b in boxes if b[0] < 1.40 and b[1] > 1.44]
    assert through and all(
        b[2] >= -1.2 + 0.12 - 1e-6 and b[3] <= -0.4 - 0.12 + 1e-6 for b in through
    )
    with pytest.raises(TrajoptError, match="no free corridor"):
        build_corridor(
            w, np.array([[1.0, -0.8, 0.74], [2.0, -0.8, 0.74]]), 0.25
        )  # through the opening


def test_boxes_that_only_touch_are_named_not_a_corridor():
    # hypothesis's find: a path at z = 1 between a block 9.4 cm below its height and one
    # 9.4 cm above, margin 0.1 m: the box before that gap grew down from the path, the box
    # after it up, and they met in the plane z = 1 (no room for a budget at the join)
    w = World(
        np.array([0.0, 4.0, 0.0, 4.0, 0.0, 2.0]),
        np.array(
            [
                [0.0, 1.0, 2.0, 3.0, 1.09375, 2.09375],
                [0.0, 1.0, 0.0, 1.0, 0.0, 0.5],
                [0.0, 1.0, 2.0, 3.0, 0.875, 0.90625],
            ]
        ),
        start=np.array([0.2, 0.2, 1.0]),
        goal=np.array([3.8, 3.8, 1.0]),
    )
    path = plan(w, resolution=0.2, margin=0.15, shortcut=True).path
    with pytest.raises(TrajoptError, match=r"overlap by only 0\.000 m \(axis z\)"):
        grow_corridor(w, path, 0.1)


@settings(max_examples=40, deadline=None)
@given(box_worlds(), st.sampled_from([0.1, 0.25]))
def test_a_grown_corridor_is_free_overlapping_and_covers_the_path(world, margin):
    try:
        path = plan(world, resolution=0.2, margin=margin + 0.05, shortcut=True).path
        joins, boxes = grow_corridor(world, path, margin)
    except (NoPathError, PlanningError, TrajoptError):
        assume(False)
    assert len(joins) == len(boxes) - 1
    for box in boxes:
        assert is_free(box, world, margin)
        assert box_distance(box, world.obstacles).min(initial=np.inf) >= margin - 1e-9
    for k, q in enumerate(joins):  # each join lies in the boxes it joins, with room around it
        for box in boxes[k : k + 2]:
            assert np.all(q >= box[0::2] - 1e-9) and np.all(q <= box[1::2] + 1e-9)
        lo = np.maximum(boxes[k][0::2], boxes[k + 1][0::2])
        hi = np.minimum(boxes[k][1::2], boxes[k + 1][1::2])
        assert np.all(hi - lo >= 0.01)  # grow_corridor's min_overlap
    # every point of the path, 1 cm apart, lies in some box
    pts = np.vstack(
        [
            a + (b - a) * s
            for a, b in itertools.pairwise(path)
            for s in np.linspace(0, 1, 101)[:, None]
        ]
    )
    inside = np.any(
        np.all(
            (pts[:, None, :] >= boxes[None, :, 0::2] - 1e-9)
            & (pts[:, None, :] <= boxes[None, :, 1::2] + 1e-9),
            axis=2,
        ),
        axis=1,
    )
    assert inside.all()


def test_a_grown_corridor_names_the_point_too_close():
    world = load_world("lab_maze_1")
    path = plan(world, margin=0.25, shortcut=True).path
    clearance = world.clearance(path).min()  # the path's own points; between them it may be less
    with pytest.raises(TrajoptError, match=r"path point \[.*\] is 0\.\d{3} m from an obstacle"):
        grow_corridor(world, path, clearance + 0.01)


def test_the_lab_maze_needs_few_large_boxes():
    # planned 5 cm clear of the corridor's margin, the first lab leg is covered by at most
    # 16 boxes (one piece each: the Crazyflie's 31 fit) whose smallest side is >= 0.1 m
    world = load_world("lab_maze_1")
    _joins, boxes = grow_corridor(world, plan(world, margin=0.30, shortcut=True).path, 0.25)
    assert len(boxes) <= 16
    assert np.min(boxes[:, 1::2] - boxes[:, 0::2]) >= 0.1
