"""Line-of-sight shortcutting keeps the margin and never lengthens a path."""

from __future__ import annotations

import numpy as np
import pytest
from quadlab.maps import bundled_names, load_world
from quadlab.planners import plan, shortcut_path


@pytest.mark.parametrize("name", bundled_names())
def test_shortcut_is_shorter_and_keeps_margin(name):
    w = load_world(name)
    dense = plan(w)
    short = plan(w, shortcut=True)
    assert short.length <= dense.length + 1e-12
    assert len(short.path) <= len(dense.path)
    assert w.path_clearance(short.path) >= 0.25
    np.testing.assert_array_equal(short.path[[0, -1]], dense.path[[0, -1]])
    assert short.info["dense_length"] == pytest.approx(dense.length)


def test_shortcut_of_a_straight_path_is_its_ends():
    w = load_world("empty_room")
    p = np.linspace([0.5, 0.5, 0.5], [4.5, 4.5, 2.5], 30)
    np.testing.assert_array_equal(shortcut_path(w, p, 0.25), p[[0, -1]])
    np.testing.assert_array_equal(shortcut_path(w, p[:2], 0.25), p[:2])
