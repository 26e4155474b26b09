"""Exact clearance: properties (hypothesis), brute force, and fcl cross-checks."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from quadlab.maps import CollisionChecker, CollisionError, load_world, world_from_dict
from quadlab.maps.clearance import points_clearance, polyline_clearance, segments_clearance

coord = st.floats(-3.0, 3.0, allow_nan=False)
point = arrays(np.float64, 3, elements=coord)


@st.composite
def boxes(draw, max_boxes=4):
    n = draw(st.integers(1, max_boxes))
    raw = draw(arrays(np.float64, (n, 3, 2), elements=st.floats(-2.0, 2.0)))
    return np.sort(raw, axis=2).reshape(n, 6)


@given(boxes(), st.data())
def test_point_inside_a_box_has_negative_clearance(bx, data):
    i = data.draw(st.integers(0, len(bx) - 1))
    lo, hi = bx[i, 0::2], bx[i, 1::2]
    if np.any(hi - lo < 1e-6):
        return
    f = data.draw(arrays(np.float64, 3, elements=st.floats(0.01, 0.99)))
    p = lo + f * (hi - lo)
    assert points_clearance(p, bx) < 0


@given(boxes(), point, point)
def test_clearance_is_1_lipschitz(bx, p, q):
    d = np.linalg.norm(p - q)
    assert abs(points_clearance(p, bx) - points_clearance(q, bx)) <= d + 1e-9


@given(boxes(), point)
def test_point_clearance_matches_definition(bx, p):
    # outside: distance to the closest point of the box; inside: minus depth to nearest face
    best = np.inf
    for b in bx:
        lo, hi = b[0::2], b[1::2]
        closest = np.clip(p, lo, hi)
        if np.all((p > lo) & (p < hi)):
            val = -np.min(np.minimum(p - lo, hi - p))
        else:
            val = np.linalg.norm(p - closest)
        best = min(best, val)
    assert points_clearance(p, bx) == pytest.approx(best, abs=1e-12)


@settings(max_examples=200)
@given(boxes(), point, point)
def test_segment_clearance_is_the_min_over_the_segment(bx, a, b):
    exact = segments_clearance(a[None], b[None], bx)[0]
    t = np.linspace(0.0, 1.0, 2001)
    dense = points_clearance(a + t[:, None] * (b - a), bx)
    step = np.linalg.norm(b - a) / 2000
    # the exact minimum is never above a sample, and at most half a step below the best one,
    # to the solver's own resolution: segments_clearance treats direction components under
    # 1e-12 m as none, which moves the segment by up to sqrt(3) 1e-12 m, plus rounding of
    # coordinates of a few metres (1e-15 m): 2e-12 m (hypothesis found 1.43e-12 at 1e-12)
    tol = 2e-12
    assert exact <= dense.min() + tol
    assert exact >= dense.min() - step / 2 - tol


def test_segment_through_thin_wall_is_negative():
    wall = np.array([[1.0, 1.02, -1.0, 1.0, 0.0, 2.0]])
    a, b = np.array([[0.0, 0.0, 1.0]]), np.array([[2.0, 0.0, 1.0]])
    assert segments_clearance(a, b, wall)[0] == pytest.approx(-0.01)
    assert polyline_clearance(np.vstack([a, b]), wall) == pytest.approx(-0.01)
    assert polyline_clearance(a, wall) == pytest.approx(1.0)


def test_no_obstacles_is_infinite_and_bad_shapes_raise():
    assert np.isinf(points_clearance(np.zeros(3), np.zeros((0, 6))))
    with pytest.raises(CollisionError, match=r"\(N, 3\)"):
        points_clearance(np.zeros((4, 2)), np.zeros((1, 6)))
    with pytest.raises(CollisionError, match="finite"):
        points_clearance(np.array([np.nan, 0, 0]), np.zeros((1, 6)))
    with pytest.raises(CollisionError, match="differ in shape"):
        segments_clearance(np.zeros((2, 3)), np.zeros((3, 3)), np.zeros((1, 6)))


@pytest.fixture(scope="module")
def maze_checker():
    w = load_world("corridor_maze")
    return w, CollisionChecker(w)


def test_fcl_agrees_with_exact_distance(maze_checker):
    w, chk = maze_checker
    rng = np.random.default_rng(7)
    a = w.lower + rng.random((400, 3)) * w.size
    b = a + rng.normal(0.0, 0.6, (400, 3))
    exact = segments_clearance(a, b, w.obstacles)
    fd = chk.segments_distance(a, b)
    out = exact > 0
    assert out.sum() > 100 and (~out).sum() > 20  # both cases exercised
    np.testing.assert_allclose(fd[out], exact[out], atol=1e-6)
    np.testing.assert_array_equal(fd[~out], 0.0)  # fcl's -1 on overlap is mapped to 0
    pe = points_clearance(a, w.obstacles)
    pd = chk.points_distance(a)
    np.testing.assert_allclose(pd[pe > 0], pe[pe > 0], atol=1e-6)
    for r in (0.0, 0.05, 0.25):
        np.testing.assert_array_equal(chk.segments_collide(a, b, r), exact < r)
        np.testing.assert_array_equal(chk.points_collide(a, r), pe < r)


def test_fcl_handles_degenerate_boxes():
    w = world_from_dict(
        {"bounds": {"extents": [0, 4, 0, 4, 0, 4]}, "blocks": [{"extents": [1, 1, 1, 1, 1, 1]}]}
    )
    chk = CollisionChecker(w)
    p = np.array([[2.0, 1.0, 1.0]])
    assert chk.points_distance(p)[0] == pytest.approx(1.0, abs=1e-6)
    assert w.clearance(p)[0] == pytest.approx(1.0)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10_000), st.integers(2, 400), st.floats(1e-4, 0.3))
def test_the_polyline_clearance_is_every_segments_least(seed, n, step):
    """``polyline_clearance`` checks exactly only the segments that can hold the least
    clearance (``segments_that_matter``, a 1-Lipschitz bound): on random walks of n points
    and steps of up to ``step`` m among random boxes (a 2 cm wall among them) it equals the
    least of every segment checked exactly, to 1e-12 m."""
    rng = np.random.default_rng(seed)
    lo = rng.uniform(-1, 1, (4, 3))
    boxes = np.column_stack(
        [lo[:, 0], lo[:, 0] + 0.4, lo[:, 1], lo[:, 1] + 0.4, lo[:, 2], lo[:, 2] + 0.4]
    )
    boxes = np.vstack([boxes, [0.0, 0.02, -1, 1, -1, 1]])
    path = np.cumsum(rng.uniform(-step, step, (n, 3)), axis=0)
    every = segments_clearance(path[:-1], path[1:], boxes).min()
    assert polyline_clearance(path, boxes) == pytest.approx(every, abs=1e-12)
