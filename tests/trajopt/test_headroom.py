"""Headroom retiming: local speed factors are exact, and the faster trajectory keeps the
geometry and every limit."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from quadlab.trajopt import TrajoptError, min_snap
from quadlab.trajopt.headroom import local_speed_factor, use_headroom
from quadlab.trajopt.limits import GRAVITY, DynamicLimits, check_limits, scale_to_limits

LIMITS = DynamicLimits(thrust_fraction=0.8, max_tilt=1.047, max_speed=6.0, max_body_rate=30.0)


def _slack(v: np.ndarray, a: np.ndarray, lim: DynamicLimits) -> np.ndarray:
    """(N,) least relative slack of the thrust (both bounds), tilt and speed limits at
    velocity v and acceleration a (negative: a limit is broken)."""
    f = a + np.array([0.0, 0.0, GRAVITY])
    fn = np.linalg.norm(f, axis=1)
    tilt = np.arccos(np.clip(f[:, 2] / fn, -1, 1))
    lo = lim.min_thrust_fraction * lim.max_thrust_accel
    return np.min(
        [
            1 - fn / lim.thrust_accel,
            fn / lo - 1,
            1 - tilt / lim.max_tilt,
            1 - np.linalg.norm(v, axis=1) / lim.max_speed,
        ],
        axis=0,
    )


@settings(max_examples=60, deadline=None)
@given(
    arrays(np.float64, (16, 3), elements=st.floats(-4, 4)),
    arrays(np.float64, (16, 3), elements=st.floats(-6, 6)),
)
def test_the_local_factor_is_where_the_first_limit_binds(v, a):
    """Brute force: at k the binding limit holds with equality, at 0.999 k all hold, and at
    1.001 k one is broken (samples already inside the limits; magnitudes below a micrometre
    per second (squared) are made zero: below REST they count as rest by design)."""
    v = np.where(np.linalg.norm(v, axis=1, keepdims=True) < 1e-6, 0.0, v)
    a = np.where(np.linalg.norm(a, axis=1, keepdims=True) < 1e-6, 0.0, a)
    inside = _slack(v, a, LIMITS) > 1e-6
    v, a = v[inside], a[inside]
    k = local_speed_factor(v, a, LIMITS)
    assert k.shape == (len(v),) and np.all(k >= 1.0 - 1e-9)
    fin = np.isfinite(k)
    kk = k[fin][:, None]
    np.testing.assert_allclose(_slack(kk * v[fin], kk**2 * a[fin], LIMITS), 0.0, atol=1e-7)
    assert np.all(_slack(0.999 * kk * v[fin], (0.999 * kk) ** 2 * a[fin], LIMITS) > 0)
    assert np.all(_slack(1.001 * kk * v[fin], (1.001 * kk) ** 2 * a[fin], LIMITS) < 0)
    assert np.all(~fin <= (np.linalg.norm(v, axis=1) < 1e-6))  # inf only when at rest


@pytest.fixture(scope="module")
def scaled():
    """A long straight then a sharp turn: uniform scaling is set by the turn."""
    w = np.array([[0, 0, 1], [6, 0, 1], [6, 0.6, 1], [2, 1.2, 1.2]], float)
    return scale_to_limits(min_snap(w, speed=1.5), LIMITS)[0]


def test_headroom_makes_it_faster_within_the_limits_on_the_same_geometry(scaled):
    out = use_headroom(scaled, LIMITS)
    assert check_limits(scaled, LIMITS).ok and check_limits(out, LIMITS).ok
    # measured: 4.09 s -> 3.44 s
    assert out.duration < 0.88 * scaled.duration
    # pinned every 0.15 s of reference time: every sample within 5 mm of the original curve
    got = out(np.linspace(0, out.duration, 400))
    ref = scaled(np.linspace(0, scaled.duration, 8000))
    assert np.linalg.norm(got[:, None] - ref[None], axis=2).min(axis=1).max() < 5e-3
    np.testing.assert_allclose(out(out.duration), scaled(scaled.duration), atol=1e-9)
    np.testing.assert_allclose(out(out.duration, 1), 0.0, atol=1e-9)


def test_no_headroom_leaves_the_pace(scaled):
    """max_factor 1: the speed factor is 1 everywhere, so only the refit's rounding moves."""
    out = use_headroom(scaled, LIMITS, max_factor=1.0)
    assert out.duration == pytest.approx(scaled.duration, rel=2e-3)


def test_bad_settings_are_refused(scaled):
    with pytest.raises(TrajoptError, match="window must be > 0"):
        use_headroom(scaled, LIMITS, window=0.0)
    with pytest.raises(TrajoptError, match="max_factor must be >= 1"):
        use_headroom(scaled, LIMITS, max_factor=0.5)
    with pytest.raises(TrajoptError, match=r"equal \(N, 3\) shapes"):
        local_speed_factor(np.zeros((4, 3)), np.zeros((4, 2)), LIMITS)
