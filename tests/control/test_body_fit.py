"""The body fit (motor lag and rotor drag by equation error): it recovers the parameters
of a synthetic flight made with known ones, and on the shared flights it fits the training
side and carries over to the held-out one.

Data: NanoBench (Ullah and Baca, arXiv 2603.09908, 2026; BSD 3-Clause), read from
../shared/flight-logs (skipped when absent; its licence stays there)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from quadlab.control.calibration.body import BodyFit, _lag, fit_body
from quadlab.control.calibration.thrust import ThrustFit
from quadlab.control.errors import FlightLogError
from quadlab.control.flightlogs.record import FlightRecord, Phase
from quadlab.control.vehicle import CRAZYFLIE, GRAVITY
from quadlab.experiments.cli import main

RATE = 100.0
THRUST = ThrustFit(
    scale=np.array([13.76, 0.98]),
    scale_std=np.zeros(2),
    mass=0.027,
    flights=(),
    v_range=(2.5, 3.45),
)
"""A thrust curve like the one fitted on the shared flights (0.37 of the firmware's)."""


def _synthetic(
    tau: float, drag: float, seed: int, seconds: float = 20.0, height: float = 0.0
) -> FlightRecord:
    """A flight rolling and pitching +-9 degrees whose logged duty makes THRUST's thrust,
    lagged by ``tau`` (s), along the body z axis, and whose only other force is the rotor
    drag (``drag`` times the default body's) on the body-frame air speed: integrated at
    1 kHz, logged at 100 Hz. The motors' thrusts differ by what the attitude needs
    (``_torque_duty``): the default inertia's angular acceleration, the drag's moment with
    the rotors ``height`` (m) above the centre of mass, and a constant torque (an
    off-centre mass)."""
    rng = np.random.default_rng(seed)
    fine = 10
    n = int(seconds * RATE * fine)
    dt = 1.0 / (RATE * fine)
    t = np.arange(n) * dt
    vbat = 3.7 - 0.2 * t / seconds
    f1, f2, p1, p2 = *rng.uniform(0.25, 0.6, 2), *rng.uniform(0, 6, 2)
    roll, pitch = 0.15 * np.sin(2 * np.pi * f1 * t + p1), 0.15 * np.sin(2 * np.pi * f2 * t + p2)
    sr, cr, sp, cp = np.sin(roll / 2), np.cos(roll / 2), np.sin(pitch / 2), np.cos(pitch / 2)
    quat = np.column_stack([sr * cp, cr * sp, -sr * sp, cr * cp])  # pitch after roll
    from scipy.spatial.transform import Rotation

    rot = Rotation.from_quat(quat).as_matrix()
    amps, phases = rng.uniform(0.02, 0.05, 4), rng.uniform(0, 6, 4)
    freqs = (0.7, 1.9, 3.1, 5.3)
    wiggle = sum(
        a * np.sin(2 * np.pi * f * t + p) for a, f, p in zip(amps, freqs, phases, strict=True)
    )
    grid = np.linspace(0.0, 4.2, 4201)
    per_motor = THRUST.mass * GRAVITY / 4 / rot[:, 2, 2] * (1.0 + wiggle)
    v_motor = np.interp(per_motor, THRUST.thrust(grid), grid)
    f = THRUST.thrust(v_motor)
    lagged = _lag(4.0 * f, dt, tau)
    w = 4.0 * np.sqrt(f / CRAZYFLIE.k_thrust)
    kd = CRAZYFLIE.rotor_drag[0] * drag
    pos = np.zeros((n, 3))
    vel = np.zeros((n, 3))
    pos[0], vel[0] = [0.0, 0.0, 1.0], [0.3, -0.2, 0.0]
    for k in range(n - 1):
        vb = rot[k].T @ vel[k]
        force = np.array([-kd * w[k] * vb[0], -kd * w[k] * vb[1], lagged[k]])
        acc = rot[k] @ force / THRUST.mass - [0.0, 0.0, GRAVITY]
        vel[k + 1] = vel[k] + dt * acc
        pos[k + 1] = pos[k] + dt * vel[k] + 0.5 * dt * dt * acc
    duty = _torque_duty(rot, vel, f, w, kd, height, tau, dt, vbat)
    keep = slice(0, n, fine)
    return FlightRecord(
        source=f"synthetic-{seed}",
        format="quadlab-sim",
        t=t[keep],
        position=pos[keep],
        velocity=vel[keep],
        quaternion=quat[keep],
        duty=duty[keep],
        vbat=vbat[keep],
        phases=(Phase("airborne", float(t[0]), float(t[keep][-1])),),
    )


def test_the_fit_recovers_the_lag_and_drag_a_flight_was_made_with():
    """Three synthetic flights made with a 40 ms motor lag and 1.5 times the default rotor
    drag: both come back within 2 ms and 2 % (what stands between: the smoothing of the
    logged positions, and the drag's share of the vertical force on a tilted body, which
    the lag fit leaves out)."""
    recs = [_synthetic(0.040, 1.5, seed) for seed in range(3)]
    fit = fit_body(recs, THRUST)
    assert isinstance(fit, BodyFit)
    assert fit.motor_time_constant == pytest.approx(0.040, abs=0.002)
    assert fit.rotor_drag_scale == pytest.approx(1.5, rel=0.02)
    # a flight made with another lag gives another value: the fit follows the data
    other = fit_body([_synthetic(0.015, 0.7, 5)], THRUST)
    assert other.motor_time_constant == pytest.approx(0.015, abs=0.002)
    assert other.rotor_drag_scale == pytest.approx(0.7, rel=0.04)  # one flight: 0.677


def _torque_duty(rot, vel, f, w, kd, height, tau, dt, vbat):
    """(n, 4) duty per firmware motor: the per-motor thrust f (n,) plus the differences
    whose torque is I w_dot - r x f_drag + a constant (rotors ``height`` m above the centre
    of mass, f_drag = -kd w v_body), commanded ahead of the motor lag ``tau`` (s) so the
    lagged thrusts make it."""
    from quadlab.control.firmware import ROTOR_MOTORS
    from scipy.spatial.transform import Rotation

    steps = Rotation.from_matrix(np.einsum("nji,njk->nik", rot[:-1], rot[1:])).as_rotvec()
    omega = np.vstack([steps / dt, steps[-1:] / dt])
    inertia = np.array(CRAZYFLIE.inertia)
    vb = np.einsum("nji,nj->ni", rot, vel)
    fx, fy = -kd * w * vb[:, 0], -kd * w * vb[:, 1]
    torque = np.gradient(omega, dt, axis=0) * inertia + np.cross(omega, omega * inertia)
    torque[:, 0] += height * fy + 2e-5
    torque[:, 1] -= height * fx + 1e-5
    torque = torque + tau * np.gradient(torque, dt, axis=0)  # ahead of the lag
    alloc = CRAZYFLIE.allocation_matrix()
    wrench = np.column_stack([np.zeros(len(f)), torque[:, :2], np.zeros(len(f))])
    per_rotor = f[:, None] + np.linalg.solve(alloc, wrench.T).T
    grid = np.linspace(0.0, 4.2, 4201)
    volts = np.interp(per_rotor, THRUST.thrust(grid), grid)
    duty = np.empty_like(volts)
    duty[:, list(ROTOR_MOTORS)] = volts / vbat[:, None] * 65535.0
    return duty


def test_the_fit_recovers_the_rotor_height_from_the_motors_torque():
    """Flights whose motors hold the drag's moment with the rotors 2.4 cm above the centre
    of mass (besides the body's angular acceleration, which the fit leaves out, and a
    constant torque it drops): the height comes back within 3 %, and flights made with
    the rotors at the centre give under 1 mm; the slow torque's residual falls with it."""
    fit = fit_body([_synthetic(0.03, 1.5, seed, height=0.024) for seed in range(3)], THRUST)
    assert fit.rotor_height == pytest.approx(0.024, rel=0.03)
    assert fit.rotor_height_std < 0.002
    name = "synthetic-0"
    assert fit.train["moment"][name] < 0.3 * fit.train["no_moment"][name]
    level = fit_body([_synthetic(0.03, 1.5, seed) for seed in (4, 5)], THRUST)
    assert abs(level.rotor_height) < 0.001


def test_a_flight_too_short_for_the_moment_filter_adds_no_rows_and_no_error():
    """A flight with under MOMENT_MIN_SAMPLES fit samples (here 1.15 s, 15 of them) gives
    the rotor height nothing, and a held-out side of only such flights reports NaN."""
    import math

    from quadlab.control.calibration.body import summary

    short = _synthetic(0.03, 1.5, 7, seconds=1.15, height=0.024)
    fit = fit_body([_synthetic(0.03, 1.5, 0, height=0.024), short], THRUST, held_out=[short])
    assert fit.rotor_height == pytest.approx(0.024, rel=0.03)
    assert "synthetic-7" not in fit.train["moment"] and "synthetic-7" in fit.train["az"]
    held = summary(fit)["held_out"]
    assert math.isnan(held["moment_mean"]) and math.isfinite(held["az_mean"])


def test_flights_without_what_the_fit_needs_are_named():
    rec = _synthetic(0.04, 1.0, 0, seconds=4.0)
    with pytest.raises(FlightLogError, match="at least one flight"):
        fit_body([], THRUST)
    import dataclasses

    with pytest.raises(FlightLogError, match="synthetic-0: no duty"):
        fit_body([dataclasses.replace(rec, duty=None)], THRUST)


def test_the_shared_flights_give_a_short_motor_lag_and_more_drag_that_carry_over(
    flight_log, tmp_path, capsys
):
    """On the official split's training flights: the motor lag 32.8 +- 5.8 ms (the default
    body's 72 ms is outside), rotor drag 1.55 +- 0.05 times the default (the replay
    refinement found 1.56 by simulation error) and the rotor drag's moment arm, 3.12 +-
    0.05 cm above the centre of mass. The held-out flights' horizontal body-frame force
    RMSE drops from 0.234 to 0.134 m/s^2 with the fitted drag (bounds: a third lower at
    least), their slow roll and pitch torque's from 0.161 to 0.059 mN m with the height
    (bound: half), and all three land in the vehicle file, which the replay then flies
    (``VehicleFile.body``)."""
    from quadlab.control.calibration import read_vehicle
    from quadlab.control.flightlogs.splits import split

    folder = flight_log("nanobench/B8_star_slow_rep1.csv.gz").parent
    train, test = split(folder)
    out = tmp_path / "v.json"
    args = ["calibrate", *map(str, train), "--holdout", *map(str, test), "--out", str(out)]
    assert main([*args, "--no-tracking", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)["body"]
    assert doc["motor_time_constant"] == pytest.approx(0.0328, abs=0.003)
    assert doc["rotor_drag_scale"] == pytest.approx(1.55, abs=0.05)
    assert doc["motor_time_constant"] + 3 * doc["motor_time_constant_std"] < 0.072
    held = doc["held_out"]
    assert held["drag_mean"] <= held["no_drag_mean"] * 2 / 3
    assert doc["rotor_height"] == pytest.approx(0.0312, abs=0.0015)
    assert 0 < doc["rotor_height_std"] < 0.003
    assert held["moment_mean"] <= held["no_moment_mean"] / 2
    veh = read_vehicle(out)
    assert veh.max_speed == pytest.approx(1.92, abs=0.05)  # the fastest training flight
    assert veh.params(3.9).calibrated_speed == veh.max_speed
    assert veh.body().motor_time_constant == pytest.approx(doc["motor_time_constant"])
    assert veh.body().rotor_drag[0] == pytest.approx(
        doc["rotor_drag_scale"] * CRAZYFLIE.rotor_drag[0]
    )
    assert veh.body().rotor_height == pytest.approx(doc["rotor_height"])
    assert veh.body().rotor_positions[:, 2] == pytest.approx([doc["rotor_height"]] * 4)
    lo, hi = veh.scenario_spreads()["motor_time_constant"]
    assert lo < doc["motor_time_constant"] < hi <= 0.072
    # --no-body keeps the default body
    assert main([*args, "--no-tracking", "--no-body"]) == 0
    capsys.readouterr()
    assert read_vehicle(Path(out)).motor_time_constant is None


def test_one_flight_calibrates_to_a_readable_file_without_spreads(flight_log, tmp_path, capsys):
    """A spread needs two flights: from one the file keeps the fitted values, no spreads
    and no held-out means (null, standard JSON: it used to write NaN, which the reader then
    refused), and a replay reads it back."""
    from quadlab.control.calibration import read_vehicle

    log = flight_log("nanobench/pid_B9_trefoil_slow_rep1.csv.gz")
    out = tmp_path / "one.json"
    assert main(["calibrate", str(log), "--out", str(out), "--no-tracking"]) == 0
    assert "one flight: no spread" in capsys.readouterr().out

    def refuse(word: str) -> None:
        raise ValueError(word)

    doc = json.loads(out.read_text(), parse_constant=refuse)
    assert doc["thrust_cubic_std"] is None and doc["residuals"]["held_out"]["mean"] is None
    assert 0.005 < doc["motor_time_constant"] < 0.2 and "motor_time_constant" not in (
        doc["refined_std"] or {}
    )
    veh = read_vehicle(out)
    assert "motor_time_constant" not in veh.scenario_spreads()  # the set's default range
    assert main(["replay", str(flight_log("nanobench/pid_B9_trefoil_slow_rep2.csv.gz")),
                 "--vehicle", str(out), "--json"]) == 0  # fmt: skip
    assert json.loads(capsys.readouterr().out)["position_rmse_m"] < 0.1


FAST_HELD_OUT = {
    "B3_figure8_fast_rep1": (0.057, 0.089),
    "B8_star_fast_rep1": (0.039, 0.078),
}
"""Held-out fast flights: replay position RMSE (m, the logged estimate error seen) with the
vehicle calibrated on the training side, with its fitted rotor height and with the rotors
at the centre of mass (measured)."""


def test_the_rotor_height_brings_the_fast_replays_onto_the_real_flights(
    firmware, flight_log, tmp_path
):
    """At speed the drag's moment tilts the real drone less than its controller asks (the
    attitude loop holds it against the moment, late): without it the replays of the fast
    held-out flights lag the real ones by 40-60 ms and tilt more. With the fitted height
    they come to FAST_HELD_OUT's first figures, and their RMS tracking error to within 1 %
    of the real one's; bounds 0.07 m, three quarters of the figure without, and 5 %."""
    import dataclasses

    from quadlab.control.calibration import read_vehicle
    from quadlab.control.flightlogs import read_log
    from quadlab.control.flightlogs.splits import split
    from quadlab.control.replay import replay

    folder = flight_log("nanobench/B8_star_slow_rep1.csv.gz").parent
    train, _ = split(folder)
    out = tmp_path / "v.json"
    assert main(["calibrate", *map(str, train), "--out", str(out), "--no-tracking"]) == 0
    veh = read_vehicle(out)
    level = dataclasses.replace(veh, rotor_height=None)
    for name in FAST_HELD_OUT:
        rec = read_log(flight_log(f"nanobench/{name}.csv.gz"))
        fitted = replay(rec, vehicle=veh, estimate_error=True).metrics
        without = replay(rec, vehicle=level, estimate_error=True).metrics
        assert fitted["position_rmse_m"] <= 0.07, name
        assert fitted["position_rmse_m"] <= 0.75 * without["position_rmse_m"], name
        assert fitted["tracking_rms_sim_m"] == pytest.approx(
            fitted["tracking_rms_real_m"], rel=0.05
        ), name


def test_a_vehicle_file_with_an_impossible_rotor_height_is_refused_naming_the_key():
    from quadlab.control.calibration.vehicle_file import vehicle_from_dict
    from quadlab.control.errors import ControlError

    doc = {"mass": 0.027, "thrust_cubic": [0.017, 0.024, -0.01, 0.0025]}
    with pytest.raises(ControlError, match=r"v.json: rotor_height: expected a number in \(-0.043"):
        vehicle_from_dict({**doc, "rotor_height": 0.1}, "v.json")
    assert vehicle_from_dict({**doc, "rotor_height": 0.024}).body().rotor_height == 0.024
    assert vehicle_from_dict(doc).body().rotor_height == 0.0  # absent: the default body's
