"""The trajectory type: evaluation, derivatives vs finite differences, hold states, shapes."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from quadlab.trajopt import FlightsimTrajectory, PiecewisePolynomial, TrajoptError, min_snap


def random_traj(seed: int, segments: int = 5, degree: int = 7) -> PiecewisePolynomial:
    rng = np.random.default_rng(seed)
    breaks = np.concatenate([[0.0], np.cumsum(rng.uniform(0.3, 2.0, segments))])
    return PiecewisePolynomial(breaks, rng.normal(0, 1, (segments, degree + 1, 4)))


@pytest.mark.parametrize("order", [1, 2, 3, 4])
def test_derivatives_match_finite_differences(order):
    tr = random_traj(1)
    t = np.linspace(0.05, tr.duration - 0.05, 200)
    t = t[np.min(np.abs(t[:, None] - tr.breaks[None, :]), axis=1) > 1e-3]  # stay off breaks
    h = 1e-6
    fd = (tr.evaluate(t + h, order - 1) - tr.evaluate(t - h, order - 1)) / (2 * h)
    np.testing.assert_allclose(tr.evaluate(t, order), fd, rtol=1e-5, atol=1e-4)
    fy = (tr.yaw(t + h, order - 1) - tr.yaw(t - h, order - 1)) / (2 * h)
    np.testing.assert_allclose(tr.yaw(t, order), fy, rtol=1e-5, atol=1e-4)


@settings(max_examples=50, deadline=None)
@given(arrays(np.float64, st.integers(1, 30), elements=st.floats(-5, 20)), st.integers(0, 5))
def test_shapes_for_any_time_array(t, order):
    tr = random_traj(2)
    out = tr.evaluate(t, order)
    assert out.shape == (len(t), 3)
    np.testing.assert_array_equal(out[0], tr.evaluate(float(t[0]), order))
    assert tr.yaw(t, order).shape == (len(t),)


def test_holds_end_states_outside():
    tr = random_traj(3)
    np.testing.assert_allclose(tr.evaluate(-1.0), tr.evaluate(0.0))
    np.testing.assert_allclose(tr.evaluate(tr.duration + 5), tr.evaluate(tr.duration))
    for k in (1, 2, 3, 4):
        np.testing.assert_array_equal(tr.evaluate(-0.5, k), 0.0)
        np.testing.assert_array_equal(tr.evaluate(tr.duration + 0.5, k), 0.0)


def test_bad_construction_names_the_shape():
    with pytest.raises(TrajoptError, match=r"coeffs: expected shape \(2, D \+ 1, 4\)"):
        PiecewisePolynomial(np.array([0.0, 1.0, 2.0]), np.zeros((2, 8, 3)))
    with pytest.raises(TrajoptError, match="start at 0"):
        PiecewisePolynomial(np.array([0.0, 1.0, 1.0]), np.zeros((2, 8, 4)))
    with pytest.raises(TrajoptError, match="finite"):
        random_traj(0).evaluate(np.nan)
    with pytest.raises(TrajoptError, match="order"):
        random_traj(0).evaluate(0.0, -1)


def test_sampling_is_uniform_and_ends_at_rest():
    tr = min_snap(np.array([[0, 0, 1], [1, 1, 1], [2, 0, 1.5]]), speed=1.0)
    s = tr.sample(100.0)
    np.testing.assert_allclose(np.diff(s.t), 0.01, atol=1e-12)
    assert s.t[0] == 0.0 and s.t[-1] >= tr.duration
    np.testing.assert_allclose(s.pos[-1], [2, 0, 1.5], atol=1e-12)
    np.testing.assert_allclose(s.vel[-1], 0.0, atol=1e-9)


def test_flightsim_adapter_returns_the_dict():
    tr = random_traj(4)
    d = FlightsimTrajectory(tr).update(0.7)
    assert set(d) == {"x", "x_dot", "x_ddot", "x_dddot", "x_ddddot", "yaw", "yaw_dot"}
    for k, key in enumerate(["x", "x_dot", "x_ddot", "x_dddot", "x_ddddot"]):
        np.testing.assert_allclose(d[key], tr.evaluate(0.7, k))
    assert d["yaw"] == pytest.approx(tr.yaw(0.7)) and d["yaw_dot"] == pytest.approx(tr.yaw(0.7, 1))
