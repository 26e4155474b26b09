"""The motors' freewheel drop (``quadlab calibrate --freewheel``): the motor stage and the
ceilings with it, the vehicle file's key, the fit on synthetic flights made with a known
drop, and on the shared flights.

Data: NanoBench (Ullah and Baca, arXiv 2603.09908, 2026; BSD 3-Clause), read from
../shared/flight-logs (skipped when absent; its licence stays there)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from quadlab.control.battery_compensation import (
    V_AT_THRUST_MAX,
    compensated_ceiling,
    compensated_thrust,
    firmware_duty,
    motor_volts,
)
from quadlab.control.calibration import fit_thrust, vehicle_from_dict
from quadlab.control.errors import ControlError
from quadlab.control.flightlogs.record import FlightRecord, Phase
from quadlab.control.vehicle import CRAZYFLIE, GRAVITY
from quadlab.experiments.cli import main

P = np.polynomial.polynomial
CUBIC = (0.0229, 0.0224, -0.0092, 0.0023)
"""N per motor in motor volts: about the shared flights' curve."""


def test_the_motor_stage_runs_the_curve_at_the_voltage_the_drop_leaves():
    """Thrust = cubic(vbat d - (1 - d) V_f) at the firmware's duty d, motor by motor; no
    drop gives the firmware's structure back; at full duty the drop costs nothing."""
    cmd = np.array([[0.05, 0.07, 0.09, 0.11], [0.02, 0.2, 0.06, 0.06]])
    for vbat in (3.2, 3.9):
        d = firmware_duty(cmd, vbat)
        got = compensated_thrust(cmd, vbat, CUBIC, freewheel=0.4)
        want = np.maximum(P.polyval(vbat * d - (1 - d) * 0.4, CUBIC), 0.0)
        assert np.allclose(got, want, rtol=0, atol=1e-12)
        assert np.allclose(
            compensated_thrust(cmd, vbat, CUBIC), P.polyval(vbat * d, CUBIC), atol=1e-12
        )
    assert motor_volts(1.0, 3.7, 0.4) == pytest.approx(3.7)
    assert motor_volts(0.0, 3.7, 0.4) == 0.0
    # a capped collective runs at duty 3.08 / vbat: the drop costs (1 - d) V_f of voltage
    capped = compensated_ceiling(3.9, CUBIC, freewheel=0.4)
    d = V_AT_THRUST_MAX / 3.9
    assert capped == pytest.approx(P.polyval(V_AT_THRUST_MAX - (1 - d) * 0.4, CUBIC), rel=1e-12)
    full = compensated_ceiling(3.9, CUBIC, collective_capped=False, freewheel=0.4)
    assert full == pytest.approx(P.polyval(3.9, CUBIC), rel=1e-12)


def test_a_drop_needs_a_fitted_curve_and_a_sane_voltage():
    with pytest.raises(ControlError, match="freewheel_drop belongs to a fitted motor_cubic"):
        CRAZYFLIE.with_changes(freewheel_drop=0.3)
    with pytest.raises(ControlError, match=r"freewheel_drop must be a voltage in \[0, 1.5\]"):
        CRAZYFLIE.with_changes(motor_cubic=CUBIC, freewheel_drop=-0.1)
    v = CRAZYFLIE.with_changes(motor_cubic=CUBIC, battery=3.9, freewheel_drop=0.4)
    assert v.firmware_max_thrust == pytest.approx(
        4 * compensated_ceiling(3.9, CUBIC, freewheel=0.4)
    )
    doc = {"mass": 0.027, "thrust_cubic": list(CUBIC), "freewheel_drop": -0.2}
    with pytest.raises(ControlError, match=r"v.json: freewheel_drop: expected a voltage in \[0"):
        vehicle_from_dict(doc, "v.json")
    assert vehicle_from_dict({**doc, "freewheel_drop": 0.4}).params(3.9).freewheel_drop == 0.4


def _flight(vbat: float, drop: float, seed: int, seconds: float = 15.0) -> FlightRecord:
    """A level flight on a battery at ``vbat`` V whose motors make CUBIC's thrust at the
    voltage the drop ``drop`` (V) leaves: heights integrated at 1 kHz, logged at 100 Hz."""
    rng = np.random.default_rng(seed)
    fine, rate = 10, 100.0
    n = int(seconds * rate * fine)
    dt = 1.0 / (rate * fine)
    t = np.arange(n) * dt
    grid = np.linspace(0.0, 4.2, 4201)
    hover_v = np.interp(0.027 * GRAVITY / 4, P.polyval(grid, CUBIC), grid)
    wiggle = sum(
        a * np.sin(2 * np.pi * f * t + p)
        for a, f, p in zip(
            rng.uniform(0.04, 0.08, 3), (0.5, 1.3, 2.9), rng.uniform(0, 6, 3), strict=True
        )
    )
    v = hover_v * (1.0 + wiggle)
    duty = (v + drop) / (vbat + drop)  # motor_volts inverted
    acc = 4.0 * P.polyval(v, CUBIC) / 0.027 - GRAVITY
    z = 1.0 + np.concatenate([[0.0], np.cumsum(np.cumsum(acc[:-1]) * dt) * dt])
    keep = slice(0, n, fine)
    m = len(t[keep])
    return FlightRecord(
        source=f"synthetic-{vbat}",
        format="quadlab-sim",
        t=t[keep],
        position=np.column_stack([np.zeros(m), np.zeros(m), z[keep]]),
        velocity=np.zeros((m, 3)),
        quaternion=np.tile([0.0, 0.0, 0.0, 1.0], (m, 1)),
        duty=np.repeat(duty[keep, None] * 65535.0, 4, axis=1),
        vbat=np.full(m, vbat),
        phases=(Phase("airborne", float(t[0]), float(t[keep][-1])),),
    )


def test_the_fit_recovers_the_drop_flights_on_several_batteries_were_made_with():
    """Flights at 3.2, 3.6 and 4.0 V made with a 0.40 V drop: the fit gives it back within
    0.03 V (measured 0.408) and the curve within 1 % where the flights hover (0.65 %); the
    firmware's structure (no drop) fits them worse (0.114 against 0.043 m/s^2). One
    battery voltage alone cannot tell the drop from the curve: the flights must hover at
    different duties."""
    recs = [_flight(vb, 0.40, k) for k, vb in enumerate((3.2, 3.6, 4.0))]
    fit = fit_thrust(recs, freewheel=True)
    assert fit.freewheel == pytest.approx(0.40, abs=0.03)
    v = np.linspace(2.6, 3.1, 6)
    assert np.allclose(fit.thrust(v), P.polyval(v, CUBIC), rtol=0.01)
    plain = fit_thrust(recs)
    assert plain.freewheel is None
    assert np.mean(list(plain.residuals.values())) > 1.5 * np.mean(list(fit.residuals.values()))


def test_the_shared_flights_fit_a_drop_that_carries_over(flight_log, tmp_path, capsys):
    """On the official split's training flights: V_f = 0.43 +- 0.27 V (loosely pinned: the
    flights' batteries span 3.0-3.9 V), and the held-out vertical-acceleration RMSE falls
    from 0.268 to 0.238 m/s^2 mean and 0.596 to 0.515 at most (bounds 0.245 and 0.53). The
    file carries the drop, and a held-out replay flies it (measured 0.049 m)."""
    from quadlab.control.flightlogs.splits import split

    folder = flight_log("nanobench/pid_B9_trefoil_slow_rep2.csv.gz").parent
    train, test = split(folder)
    out = tmp_path / "v.json"
    args = ["calibrate", *map(str, train), "--holdout", *map(str, test), "--out", str(out)]
    assert main([*args, "--freewheel", "--no-tracking", "--no-body", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["freewheel_drop"] == pytest.approx(0.43, abs=0.03)
    assert 0.1 < doc["freewheel_drop_std"] < 0.5
    held = doc["residuals"]["held_out"]
    assert held["mean"] <= 0.245 and held["max"] <= 0.53
    assert "freewheel drop" in doc["identifiable"]
    assert main(["replay", str(folder / "pid_B9_trefoil_slow_rep2.csv.gz"), "--vehicle",
                 str(out), "--json"]) == 0  # fmt: skip
    assert json.loads(capsys.readouterr().out)["position_rmse_m"] <= 0.07
    # without the flag the file keeps the firmware's structure
    assert main([*args, "--no-tracking", "--no-body"]) == 0
    capsys.readouterr()
    assert json.loads(out.read_text()).get("freewheel_drop") is None
    assert dataclasses.is_dataclass(vehicle_from_dict(json.loads(out.read_text())))
