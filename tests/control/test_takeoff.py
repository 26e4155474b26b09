"""The high-level commander's take-off fitted to a log (``control.flightlogs.takeoff``).

Data: NanoBench (Ullah and Baca, arXiv 2603.09908, 2026; BSD 3-Clause), read from
../shared/flight-logs (skipped when absent; its licence stays there)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from quadlab.control.errors import FlightLogError
from quadlab.control.flightlogs import read_log
from quadlab.control.flightlogs.record import Phase
from quadlab.control.flightlogs.takeoff import (
    TakeoffRamp,
    _shape,
    takeoff_feed_forward,
    takeoff_ramp,
)

NB = "nanobench/"
QUIET = NB + "mellinger_B9_trefoil_medium_rep2.csv.gz"


@settings(max_examples=30, deadline=None)
@given(
    z0=st.floats(-0.2, 0.3),
    rise=st.floats(0.2, 2.0),
    duration=st.floats(0.5, 4.0),
)
def test_the_ramps_derivatives_are_its_own(z0, rise, duration):
    """Velocity and acceleration against central differences of the height and velocity
    (h = 1e-5 s; 1e-6 relative to the peak), zero velocity and acceleration at both ends
    and beyond, the shape's ends 0 and 1."""
    ramp = TakeoffRamp(z0, z0 + rise, 10.0, duration, 12.0, 0.0)
    t = np.linspace(9.5, 10.0 + duration + 0.5, 401)
    h = 1e-5
    for order in (1, 2):
        fd = (ramp(t + h, order - 1) - ramp(t - h, order - 1)) / (2 * h)
        peak = np.abs(ramp(t, order)).max()
        np.testing.assert_allclose(ramp(t, order), fd, atol=1e-6 * peak + 1e-9)
    ends = np.array([9.0, 10.0, 10.0 + duration, 20.0])
    np.testing.assert_allclose(ramp(ends, 1), 0.0, atol=1e-12)
    np.testing.assert_allclose(ramp(ends, 2), 0.0, atol=1e-12)
    assert _shape(np.array([0.0]), 0)[0] == 0.0 and _shape(np.array([1.0]), 0)[0] == 1.0
    with pytest.raises(FlightLogError, match="derivative order 3"):
        ramp(t, 3)


def _with_setpoint_height(rec, z):
    sp = rec.setpoint_position.copy()
    sp[:, 2] = z
    return dataclasses.replace(rec, setpoint_position=sp)


def test_the_fit_gives_back_a_logged_ramp_through_its_stalls(flight_log):
    """A ramp of 1.000 m from 0.05 m over 2.0 s, starting 0.3 s before the log (a log that
    begins mid-ramp, as the B9 ones do), logged with two stalls of 0.12 s and their
    catch-ups: the fit gives back the heights within 3 mm, the start within 15 ms, the
    duration within 30 ms, and the velocity within 0.03 m/s RMS over the log's part of the
    ramp. A step of the setpoint is refused, and so is a log without a take-off phase."""
    rec = read_log(flight_log(QUIET))
    t = rec.t - rec.t[0]
    true = TakeoffRamp(0.05, 1.0, rec.t[0] - 0.3, 2.0, 0.0, 0.0)
    z = true(rec.t)
    for a in (0.5, 1.1):  # the setpoint log stalls, then catches up in one sample
        stall = (t >= a) & (t < a + 0.12)
        z[stall] = z[np.argmax(stall)]
    fit = takeoff_ramp(_with_setpoint_height(rec, z))
    assert fit is not None
    assert fit.start_height == pytest.approx(0.05, abs=0.003)
    assert fit.height == pytest.approx(1.0, abs=0.003)
    assert fit.t0 - true.t0 == pytest.approx(0.0, abs=0.015)
    assert fit.duration == pytest.approx(2.0, abs=0.03)
    on = rec.t < true.t0 + true.duration
    err = fit(rec.t[on], 1) - true(rec.t[on], 1)
    assert float(np.sqrt(np.mean(err**2))) <= 0.03
    ff = takeoff_feed_forward(_with_setpoint_height(rec, z))
    assert ff.shape == (len(rec.t), 6) and np.all(ff[:, [0, 1, 3, 4]] == 0.0)
    assert np.all(ff[~(rec.t < fit.t0 + fit.duration)] == 0.0)
    step = np.where(t < 0.6, 0.05, 1.0)
    assert takeoff_ramp(_with_setpoint_height(rec, step)) is None
    air = rec.phase("airborne")
    assert (
        takeoff_ramp(dataclasses.replace(rec, phases=(Phase("airborne", air.start, air.end),)))
        is None
    )
    assert np.all(takeoff_feed_forward(_with_setpoint_height(rec, step)) == 0.0)


def test_every_shared_flights_take_off_is_the_commanders_ramp(split_records):
    """All 35 shared flights fit, with a median residual over the rise of at most 2.5 cm
    (measured 0.8-23 mm, median 7 mm), a height within 2 cm of the logged one at the
    ramp's end (0.5 m or 1 m; measured at most 1.5 cm, B5_helix_slow's, and 8 mm on the
    Mellinger flights, whose controller takes the feed-forward) and a duration of 1.4-3.0 s
    (measured 1.48-2.82 s)."""
    recs = split_records[0] + split_records[1]
    assert len(recs) == 35
    for rec in recs:
        fit = takeoff_ramp(rec)
        assert fit is not None, rec.source
        assert fit.residual_m <= 0.025, (rec.source, fit)
        logged = rec.setpoint_position[np.searchsorted(rec.t, fit.end), 2]
        assert fit.height == pytest.approx(logged, abs=0.02), rec.source
        assert 1.4 <= fit.duration <= 3.0, (rec.source, fit)
