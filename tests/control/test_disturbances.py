"""Each disturbance on its own changes a flight the way it should (quadlab's direct loop;
the firmware loops' are in test_loops.py)."""

from __future__ import annotations

import numpy as np
import pytest
from quadlab.control import Disturbances, simulate
from quadlab.control.errors import ControlError
from quadlab.trajopt import min_snap


@pytest.fixture(scope="module")
def flight():
    tr = min_snap(np.array([[0, 0, 1], [2, 0, 1], [2, 2, 1.5]], float), speed=1.0)
    return tr, simulate(tr)


def test_latency_eats_the_attitude_loops_phase_margin():
    """A measurement delay costs the attitude loop (kw = 57 1/s) phase: on a 0.5 m x step
    its peak body rate grows with the delay (2.9, 3.3, 3.6 rad/s at 0, 6, 10 ms) and past
    about 15 ms the direct loop loses control. (The offboard loop's radio latency sits
    outside the firmware's attitude loop, which reads the gyro without delay.)"""
    from quadlab.control.step_response import StepReference

    ref = StepReference(np.array([0, 0, 1.0]), np.array([0.5, 0, 0]), 0.5, 6.0)

    def peak_rate(latency):
        log = simulate(
            ref, None, disturbances=Disturbances(latency=latency), t_final=6.0, settle_time=0
        )
        return log.status, float(np.abs(log.states[:, 10:13]).max())

    rates = [peak_rate(d) for d in (0.0, 0.006, 0.01)]
    assert all(s == "completed" for s, _ in rates)
    assert rates[0][1] < rates[1][1] < rates[2][1]
    assert peak_rate(0.03)[0] == "diverged"


@pytest.mark.parametrize("sign", [1, -1])
def test_a_mass_error_sags_or_lifts_the_flight(flight, sign):
    """No integrator: a vehicle 10 % heavier than the controller believes flies below its
    reference on average (lighter: above), by about g x 0.1 / Kp at rest (0.11 m; less
    on the move)."""
    tr, calm = flight
    log = simulate(tr, disturbances=Disturbances(mass_error=0.1 * sign))
    dz = log.positions[:, 2] - log.reference[:, 2]
    calm_dz = calm.positions[:, 2] - calm.reference[:, 2]
    assert sign * (dz.mean() - calm_dz.mean()) < -0.03
    # at the end, at rest: the static sag e = g dm / (m Kp) for the controller's model
    from quadlab.control import report_gains

    kp = report_gains().kp[2]
    # the controller commands m (g + Kp e); the true mass m (1 + d) needs m (1 + d) g, so
    # at rest e = d g / Kp below the reference
    assert dz[-1] == pytest.approx(-sign * 0.1 * 9.81 / kp, rel=0.05)


@pytest.mark.parametrize(
    "field, small, large",
    [
        ("position_noise", 0.002, 0.01),
        ("velocity_noise", 0.01, 0.05),
        ("attitude_noise", 0.005, 0.02),
        ("rate_noise", 0.02, 0.1),
    ],
)
def test_each_measurement_noise_makes_the_flight_noisier(flight, field, small, large):
    tr, calm = flight
    a = simulate(tr, disturbances=Disturbances(**{field: small}, seed=1))
    b = simulate(tr, disturbances=Disturbances(**{field: large}, seed=1))

    # the jitter of the flown path: second differences of position
    def jitter(log):
        return float(np.abs(np.diff(log.positions, 2, axis=0)).mean())

    assert jitter(calm) < jitter(a) < jitter(b)
    assert not np.array_equal(a.positions, calm.positions)


def test_gusts_follow_their_first_order_model():
    """The gust process is first-order Gauss-Markov: stationary standard deviation gust_std
    and lag-k autocorrelation exp(-k dt / tau); a longer time constant gives slower gusts."""
    n, dt = 200_000, 0.002
    for tau in (0.5, 2.0):
        w = Disturbances(gust_std=0.3, gust_time_constant=tau, seed=5).wind_series(n, dt)
        g = w[n // 10 :, 0]
        assert g.std() == pytest.approx(0.3, rel=0.1)
        for k in (50, 250):
            r = np.corrcoef(g[:-k], g[k:])[0, 1]
            assert r == pytest.approx(np.exp(-k * dt / tau), abs=0.05)


def test_the_estimate_error_follows_its_model_and_moves_the_flown_path(flight):
    """The estimate's error is first-order Gauss-Markov per axis (its own standard
    deviation, lag-k autocorrelation exp(-k dt / tau), started stationary), and a controller
    follows its estimate: the flown path carries the slow error that white noise of the
    same size averages out. At the shared flights' 2 / 2 / 1 cm over 0.47 s
    (``calibration.estimator``; 3 cm in all) the report controller's flight lies 1.5-3 cm
    RMS from the calm one on each of four seeds, where 2 cm of white noise moves it under
    3 mm; measured 1.9-2.3 cm and 1.5 mm."""
    n, dt = 200_000, 0.002
    e = Disturbances(estimate_error=(0.02, 0.01, 0.0), estimate_error_time=0.3, seed=2)
    x = e.noise_series(n, dt)[:, 0:3]
    assert x[:, 0].std() == pytest.approx(0.02, rel=0.1)
    assert x[:, 1].std() == pytest.approx(0.01, rel=0.1)
    assert not x[:, 2].any()
    for k in (50, 150):
        r = np.corrcoef(x[:-k, 0], x[k:, 0])[0, 1]
        assert r == pytest.approx(np.exp(-k * dt / 0.3), abs=0.05)
    tr, calm = flight

    def apart(dist):
        log = simulate(tr, disturbances=dist)
        m = min(len(log.positions), len(calm.positions))
        return float(np.sqrt(np.mean(np.sum((log.positions[:m] - calm.positions[:m]) ** 2, 1))))

    for seed in range(4):
        slow = Disturbances(estimate_error=(0.02, 0.02, 0.01), estimate_error_time=0.47, seed=seed)
        assert 0.015 <= apart(slow) <= 0.03, seed
    assert apart(Disturbances(position_noise=0.02, seed=1)) <= 0.003
    with pytest.raises(ControlError, match="estimate_error"):
        Disturbances(estimate_error=(0.02, -0.01, 0.0))


def test_steady_wind_pushes_the_vehicle_downwind(flight):
    tr, calm = flight
    log = simulate(tr, disturbances=Disturbances(wind=(1.5, 0.0, 0.0)))
    dx = (log.positions[:, 0] - log.reference[:, 0]).mean()
    assert dx - (calm.positions[:, 0] - calm.reference[:, 0]).mean() > 0.01


@pytest.mark.parametrize("time", [0.0, -1.0, 61.0, float("nan"), True])
def test_the_estimate_errors_time_is_checked_alike_everywhere(time):
    """The estimate error's correlation time must lie in (0, 60] s in the disturbances, the
    scenario set and a vehicle file alike, each error naming where the value was."""
    from quadlab.control.calibration.vehicle_file import vehicle_from_dict
    from quadlab.control.scenarios import ScenarioSpec

    with pytest.raises(ControlError, match=r"disturbances.estimate_error_time: .*\(0, 60\]"):
        Disturbances(estimate_error_time=time)
    with pytest.raises(ControlError, match=r"scenarios.estimate_error_time: .*\(0, 60\]"):
        ScenarioSpec(estimate_error_time=time)
    doc = {"mass": 0.03, "thrust_cubic": [0.0, 0.01, 0.0, 0.0], "estimate_error_time": time}
    finite = isinstance(time, float) and np.isfinite(time)  # else refused as not a number
    expect = r"\(0, 60\]" if finite else "expected finite numbers"
    with pytest.raises(ControlError, match=r"v.json: estimate_error_time: .*" + expect):
        vehicle_from_dict(doc, "v.json")
