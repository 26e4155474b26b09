"""Safe flight corridors: a box never contains an obstacle (nor comes within the margin)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from quadlab.maps import load_world, world_from_dict
from quadlab.planners import NoPathError, PlanningError, plan
from quadlab.trajopt import TrajoptError
from quadlab.trajopt.corridor import box_distance, build_corridor, grow_box, is_free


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
