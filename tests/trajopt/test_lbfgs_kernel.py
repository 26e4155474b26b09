"""The compiled corridor solve (``_lbfgs_kernel``): its duration map, its gradient against
central finite differences, and its minimum against scipy's L-BFGS-B on the same penalised
objective (the solver it replaced, a real peer)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from quadlab.trajopt.limits import DynamicLimits
from quadlab.trajopt.spatiotemporal import CorridorProblem, TrackingBudget, solve_corridor
from quadlab.trajopt.spatiotemporal import _lbfgs_kernel as LK
from quadlab.trajopt.spatiotemporal import lbfgs_backend as lb
from quadlab.trajopt.spatiotemporal._penalty_kernel import _phi
from quadlab.trajopt.spatiotemporal.minco import MincoSystem

LIMITS = DynamicLimits(thrust_fraction=0.8, max_tilt=1.047, max_speed=6.0, max_body_rate=30.0)


def _chain(S: int) -> CorridorProblem:
    """S unit boxes along x, each overlapping the next by 0.2 m, 1 m high."""
    boxes = np.array([[i - 0.1, i + 1.1, -0.5, 0.5, 0.5, 1.5] for i in range(S)], float)
    budget = TrackingBudget(0.01, 2e-4, 2e-3)
    return CorridorProblem(boxes, [0.3, 0.0, 1.0], [S - 0.3, 0.1, 1.1], LIMITS, budget)


@given(st.floats(1e-6, 1e3))
def test_the_duration_map_inverts(y):
    tau = LK.time_unmap(y)
    assert LK.time_map(tau)[0] == pytest.approx(y, rel=1e-9, abs=1e-12)


def test_the_duration_maps_derivative_is_right():
    """m' against central differences (h = 1e-6, to 1e-8 relative)."""
    h = 1e-6
    for tau in (-3.0, -0.5, 0.0, 0.5, 3.0):
        fd = (LK.time_map(tau + h)[0] - LK.time_map(tau - h)[0]) / (2 * h)
        assert LK.time_map(tau)[1] == pytest.approx(fd, rel=1e-8)


@settings(max_examples=25, deadline=None)
@given(st.integers(1, 5), st.integers(0, 2**31 - 1), st.sampled_from([1e1, 1e3, 1e6]))
def test_the_compiled_gradient_is_the_objectives(S, seed, weight):
    """At random joins and durations (some constraints broken), every gradient entry
    against a central difference (h = 1e-6), to 1e-5 of the largest entry."""
    p = _chain(S)
    rng = np.random.default_rng(seed)
    mi, mk = MincoSystem(S).kernel_arrays()
    P = lb._kernel_constants(p)
    start, goal = np.asarray(p.start, float), np.asarray(p.goal, float)
    tmin = np.ascontiguousarray(p.duration_bounds[0], float)
    q0, T0 = lb._initial(p, None)
    q = q0 + rng.normal(0.0, 0.1, q0.shape)
    tau = [LK.time_unmap(t * rng.uniform(0.5, 1.5) - m) for t, m in zip(T0, tmin, strict=True)]
    x = np.concatenate([q.ravel(order="F"), tau])
    g = LK.evaluate(x, S, start, goal, tmin, mi, mk, P, weight, 0.0)[1]
    fd = np.empty_like(x)
    for i in range(len(x)):
        e = np.zeros_like(x)
        e[i] = 1e-6
        fp = LK.evaluate(x + e, S, start, goal, tmin, mi, mk, P, weight, 0.0)[0]
        fm = LK.evaluate(x - e, S, start, goal, tmin, mi, mk, P, weight, 0.0)[0]
        fd[i] = (fp - fm) / 2e-6
    np.testing.assert_allclose(g, fd, atol=1e-5 * max(np.abs(fd).max(), 1.0))


@pytest.mark.parametrize("S", [2, 4, 6])
def test_the_compiled_solve_is_as_good_as_scipys_lbfgsb(S):
    """The same penalised objective minimised by scipy's L-BFGS-B (``method="lbfgsb"``,
    bounded joins, T = e^tau): the compiled solve keeps every constraint without slowing
    and is no longer than scipy's by more than 0.2 % (measured: 1.0427, 1.4047, 1.7218 s
    against 1.0427, 1.4049, 1.7219 s; its speed is bench_flight_ready's)."""
    p = _chain(S)
    ours = solve_corridor(p, method="compiled")
    peer = solve_corridor(p, method="lbfgsb")
    assert ours.dilation == 1.0 and not lb.check_solution(p, ours.trajectory, ours.budget)
    assert ours.trajectory.duration <= peer.trajectory.duration * 1.002


def test_an_unknown_method_is_named():
    from quadlab.trajopt import TrajoptError

    with pytest.raises(TrajoptError, match="unknown corridor method 'newton'"):
        solve_corridor(_chain(2), method="newton")


@settings(max_examples=40, deadline=None)
@given(st.floats(1e-4, 1.0), st.floats(1e-4, 2.0))
def test_the_smoothed_exact_penalty_and_its_derivative(mu, v):
    """phi(v) for mu > 0 against a central difference of itself, continuous with its
    derivative at v = mu (value mu / 2, slope 1), and the cubic at mu = 0. (The step scales
    with the larger of mu and v: at v = 2, mu = 1e-4 a step of 1e-7 mu drowned in rounding,
    4e-5 of the slope.)"""
    h = 1e-6 * max(mu, v)
    der = _phi(v, mu)[1]
    fd = (_phi(v + h, mu)[0] - _phi(max(v - h, 1e-300), mu)[0]) / (2 * h)
    assert der == pytest.approx(fd, rel=1e-5, abs=1e-6)
    assert _phi(mu, mu)[0] == pytest.approx(mu / 2) and _phi(mu, mu)[1] == pytest.approx(1.0)
    assert _phi(v, 0.0) == pytest.approx((v**3, 3 * v**2))


def test_a_warm_start_at_the_floors_is_not_frozen_there():
    """Durations started on their floors would stay there (dT/dtau = T - T_min = 0): the
    compiled solve lifts them first (``LIFT``). With floors at 0.8x the cold solve's
    durations and the start on them, it finds the cold solve's trajectory (measured
    1.40461 against 1.40471 s; within 0.2 %); unlifted, it fails the thrust check."""
    from dataclasses import replace

    p = _chain(4)
    cold = solve_corridor(p, method="compiled")
    floors = 0.8 * cold.durations
    warm = solve_corridor(
        replace(p, min_durations=tuple(floors)), method="compiled", durations=floors
    )
    assert warm.trajectory.duration == pytest.approx(cold.trajectory.duration, rel=2e-3)
    assert np.all(warm.durations > floors * 1.1)
