"""planners.endpoints.hover_point: the nearest end point that leaves a hover the room."""

from __future__ import annotations

import numpy as np
import pytest
from quadlab.maps import world_from_dict
from quadlab.maps.clearance import segments_clearance
from quadlab.planners.endpoints import hover_clearance, hover_point

BELOW, ABOVE = 0.0577, 0.0522  # the report controller's hover range at +-5 % (control.hover)
NEED = 0.255  # margin 0.25 + 5 mm


def _world(top: float = 1.6, blocks=((0.0, 4.0, 0.0, 2.0, 0.0, 0.5),)):
    return world_from_dict(
        {
            "bounds": {"extents": [0, 4, 0, 2, 0, top]},
            "blocks": [{"extents": list(b)} for b in blocks],
        }
    )


EZ = np.array([0.0, 0.0, 1.0])


def _segment_clearance(w, p):
    return segments_clearance((p - BELOW * EZ)[None], (p + ABOVE * EZ)[None], w.obstacles)[0]


def test_a_goal_above_a_block_rises_by_what_the_sag_needs():
    # maze_2022_2's case: 0.301 m above a block; the hover 5.77 cm below it needs 1.2 cm more
    w = _world()
    g = np.array([2.0, 1.0, 0.801])
    p = hover_point(w, g, NEED, BELOW, ABOVE, 0.1 - BELOW)
    np.testing.assert_allclose(p[:2], g[:2], atol=0)
    assert p[2] - g[2] == pytest.approx(NEED + BELOW - 0.301, abs=1e-3)  # the nearest: 1 mm steps
    assert _segment_clearance(w, p) >= NEED
    assert _segment_clearance(w, p - 1e-3 * EZ) < NEED


def test_a_goal_under_a_ceiling_block_sinks():
    w = _world(blocks=((0.0, 4.0, 0.0, 2.0, 1.3, 1.6),))
    g = np.array([2.0, 1.0, 1.0])  # 0.3 m below the block: the hover 5.2 cm above needs 0.7 cm
    p = hover_point(w, g, NEED, BELOW, ABOVE, 0.1 - BELOW)
    assert g[2] - p[2] == pytest.approx(NEED + ABOVE - 0.3, abs=1e-3)
    assert _segment_clearance(w, p) >= NEED


@pytest.mark.parametrize(
    ("z", "top", "blocks", "why"),
    [
        (1.0, 1.6, ((0.0, 4.0, 0.0, 2.0, 0.0, 0.5),), "room to spare"),
        (0.76, 1.6, ((0.0, 4.0, 0.0, 2.0, 0.0, 0.5),), "needs 5.2 cm, more than 4.23"),
        (0.801, 0.85, ((0.0, 4.0, 0.0, 2.0, 0.0, 0.5),), "a shift up leaves the room"),
        (0.8, 1.6, ((0, 4, 0, 2, 0, 0.5), (0, 4, 0, 2, 1.1, 1.6)), "a block above and below"),
    ],
)
def test_the_goal_stays_where_it_has_room_or_no_point_has(z, top, blocks, why):
    w = _world(top, blocks)
    g = np.array([2.0, 1.0, z])
    np.testing.assert_array_equal(hover_point(w, g, NEED, BELOW, ABOVE, 0.1 - BELOW), g, why)


def test_no_shift_allowed_is_the_goal():
    w = _world()
    g = np.array([2.0, 1.0, 0.801])
    np.testing.assert_array_equal(hover_point(w, g, NEED, BELOW, ABOVE, -0.01), g)
    assert _segment_clearance(w, hover_point(w, g, NEED, BELOW, ABOVE, 0.0)) < NEED


def test_the_hover_range_is_checked_as_a_segment_through_thin_walls():
    # a 2 cm plate between the hover's lowest and highest points: both ends are clear of
    # it, the segment is not
    w = _world(blocks=((0.0, 4.0, 0.0, 2.0, 0.99, 1.01),))
    p = np.array([2.0, 1.0, 1.04])
    ends = np.array([p - BELOW * EZ, p + ABOVE * EZ])
    assert np.all(w.clearance(ends) > 0.0)
    assert hover_clearance(w, p, BELOW, ABOVE)[0] <= 0.0
    # beside the room's ceiling: the range leaves the bounds
    assert hover_clearance(_world(top=1.05, blocks=()), p, BELOW, ABOVE)[0] == -np.inf
    np.testing.assert_allclose(
        hover_clearance(_world(), np.array([[2.0, 1.0, 1.0], [2.0, 1.0, 0.9]]), BELOW, ABOVE),
        [1.0 - BELOW - 0.5, 0.9 - BELOW - 0.5],
        atol=1e-12,
    )
