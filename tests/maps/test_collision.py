"""The margin rule for paths and sampled curves."""

from __future__ import annotations

import numpy as np
import pytest
from quadlab.maps import CollisionError, check_path, check_samples, world_from_dict

THIN = world_from_dict(
    {"bounds": {"extents": [0, 4, 0, 2, 0, 2]}, "blocks": [{"extents": [2.0, 2.02, 0, 2, 0, 2]}]}
)


def test_capsules_catch_a_2cm_wall_between_vertices():
    res = check_path(THIN, np.array([[0.5, 1, 1], [3.5, 1, 1]]), margin=0.0)
    assert not res.ok and res.first_violation == 0
    assert res.min_clearance == pytest.approx(-0.01)


def test_samples_cannot_step_over_a_2cm_wall():
    # samples 0.3 m apart straddling the wall without one landing in it
    x = np.array([1.4, 1.7, 2.3, 2.6])
    pts = np.column_stack([x, np.ones(4), np.ones(4)])
    assert np.all(THIN.clearance(pts) > 0.25)  # each sample alone looks clear
    res = check_samples(THIN, pts, margin=0.0)
    assert not res.ok and res.spacing == pytest.approx(0.6)


def test_samples_and_capsules_pass_a_clear_path():
    path = np.array([[0.5, 1, 0.5], [1.5, 1, 0.5], [1.5, 1.5, 1.5]])
    assert check_path(THIN, path, margin=0.25).ok
    t = np.linspace(0, 1, 50)[:, None]
    pts = path[0] + t * (path[1] - path[0])
    res = check_samples(THIN, pts, margin=0.25)
    assert res.ok and res.min_clearance == pytest.approx(0.5)


def test_margin_boundary_is_respected():
    path = np.array([[1.0, 0.5, 1.0], [1.0, 1.5, 1.0]])  # 1.0 m from the wall
    assert check_path(THIN, path, margin=0.99).ok
    assert not check_path(THIN, path, margin=1.01).ok


def test_spacing_smaller_than_gaps_is_refused():
    pts = np.array([[0.5, 1, 1], [1.5, 1, 1]])
    with pytest.raises(CollisionError, match="spacing"):
        check_samples(THIN, pts, margin=0.1, spacing=0.5)
    with pytest.raises(CollisionError, match="margin"):
        check_path(THIN, pts, margin=-1.0)


def test_samples_outside_the_bounds_fail_the_check():
    w = world_from_dict({"bounds": {"extents": [0, 1, 0, 1, 0, 1]}, "blocks": []})
    inside = np.array([[0.5, 0.5, z] for z in np.linspace(0.2, 1.0, 81)])
    ok = check_samples(w, inside, 0.1)
    assert ok.ok and ok.outside_bounds == 0  # on the ceiling still counts as inside
    out = check_samples(w, np.vstack([inside, [[0.5, 0.5, 1.01]]]), 0.1)
    assert not out.ok and out.outside_bounds == 1 and out.first_violation == 81
