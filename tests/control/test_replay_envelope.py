"""A replay's thrust envelope (``control.replay_envelope``) and the time a real flight spent
with a motor at full duty (``replay.compare``'s ``full_duty_s``).

Data: NanoBench (Ullah and Baca, arXiv 2603.09908, 2026; BSD 3-Clause), read from
../shared/flight-logs (skipped when absent; its licence stays there)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from quadlab.control.errors import ControlError
from quadlab.control.flightlogs import read_log
from quadlab.control.replay import FULL_DUTY, ReplayResult, compare
from quadlab.control.replay_envelope import ThrustEnvelope, thrust_envelope
from quadlab.experiments.cli import main

PID_FAST = "nanobench/pid_B9_trefoil_fast_rep2.csv.gz"
QUIET = "nanobench/mellinger_B9_trefoil_medium_rep2.csv.gz"
RAMP = "nanobench/B6_linear_ramp_rep2.csv.gz"


def _logged_as_replay(rec) -> ReplayResult:
    """The log's own motion capture over its airborne phase, as a replay (error 0)."""
    air = rec.phase("airborne")
    w = (rec.t >= air.start) & (rec.t <= air.end)
    states = np.zeros((int(w.sum()), 17))
    states[:, :3] = rec.position[w]
    return ReplayResult(rec.t[w], states, np.zeros((len(states), 4)), (air.start, air.end))


def test_full_duty_time_counts_the_samples_with_a_motor_at_full_duty(flight_log):
    """Motor 2 at 65535 over exactly 1.5 s of the airborne phase and every motor at 40000
    elsewhere: 1.5 s within one sample (0.011 s); 0 at just below FULL_DUTY; None without
    duty; the comparison against the log itself is 0 m."""
    rec = read_log(flight_log(QUIET))
    air = rec.phase("airborne")
    duty = np.full((len(rec.t), 4), 40000.0)
    span = (rec.t >= air.start + 2.0) & (rec.t < air.start + 3.5)
    duty[span, 1] = 65535.0
    m = compare(dataclasses.replace(rec, duty=duty), _logged_as_replay(rec))
    assert m["full_duty_s"] == pytest.approx(1.5, abs=0.011)
    assert m["position_rmse_m"] == 0.0
    duty[span, 1] = FULL_DUTY * 65535.0 - 1.0
    assert compare(dataclasses.replace(rec, duty=duty), _logged_as_replay(rec))["full_duty_s"] == 0
    assert (
        compare(dataclasses.replace(rec, duty=None), _logged_as_replay(rec))["full_duty_s"] is None
    )


def test_the_envelope_refuses_what_it_cannot_scale(flight_log, calibrated):
    """No vehicle file, a file without a spread, a spread outside (0, 0.5): ControlError
    naming what is missing, before anything is replayed."""
    rec = read_log(flight_log(QUIET))
    with pytest.raises(ControlError, match="needs a calibrated vehicle file"):
        thrust_envelope(rec, None)
    with pytest.raises(ControlError, match="no thrust_spread"):
        thrust_envelope(rec, dataclasses.replace(calibrated, thrust_spread=None))
    for bad in (0.0, 0.5, -0.1, float("nan"), "2%"):
        with pytest.raises(ControlError, match="thrust spread"):
            thrust_envelope(rec, calibrated, bad)


def test_the_envelope_tells_a_replay_the_days_thrust_sets_from_one_it_does_not(
    firmware, flight_log, calibrated
):
    """With the split's training curve (spread 2.4 %): the held-out Mellinger medium
    trefoil, never at full duty, moves 7 mm over +-1 spread (bound 1 cm); the held-out PID
    fast trefoil (a motor at full duty for 1.19 s, its height loop ringing by 0.6 m on a
    3.2-3.5 V battery) replays 0.13 m off at the curve, 0.27 m at -1 spread and 0.11 m at
    +1: it moves by about its error (bound >= 0.03 m), and more thrust
    brings it closer, the flight's drone being above the curve at its highest duty. The ramp
    had a motor at full duty for 5.9 s (+-0.1)."""
    quiet = thrust_envelope(read_log(flight_log(QUIET)), calibrated)
    assert quiet.spread == pytest.approx(calibrated.thrust_spread)
    assert quiet.scales == pytest.approx((1 - quiet.spread, 1 + quiet.spread))
    assert quiet.moved_m <= 0.01
    rec = read_log(flight_log(PID_FAST))
    env = thrust_envelope(rec, calibrated)
    lo, hi = env.position_rmse_m
    assert lo > env.nominal_m > hi
    assert env.moved_m >= 0.03
    assert isinstance(env, ThrustEnvelope) and env.as_dict()["moved_m"] == env.moved_m
    ramp = read_log(flight_log(RAMP))
    m = compare(ramp, _logged_as_replay(ramp))
    assert m["full_duty_s"] == pytest.approx(5.9, abs=0.1)


def test_the_replay_command_gives_the_envelope(firmware, flight_log, calibrated, tmp_path, capsys):
    """``quadlab replay --thrust-envelope --json`` gives the envelope at the file's spread
    and the full-duty time; without a vehicle file it exits 2 with one line."""
    log = str(flight_log(PID_FAST))
    calibrated.write(tmp_path / "v.json")
    args = ["replay", log, "--vehicle", str(tmp_path / "v.json"), "--thrust-envelope"]
    assert main([*args, "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    env = doc["thrust_envelope"]
    assert env["spread"] == pytest.approx(calibrated.thrust_spread)
    assert env["nominal_m"] == doc["position_rmse_m"]
    assert doc["full_duty_s"] == pytest.approx(1.19, abs=0.02)
    assert main(args) == 0
    assert "flight-to-flight spread" in capsys.readouterr().out
    assert main(["replay", log, "--thrust-envelope"]) == 2
    err = capsys.readouterr().err.strip()
    assert "--thrust-envelope needs --vehicle" in err and "\n" not in err


def test_the_ramp_hangs_on_its_thrust_to_half_a_per_cent(firmware, flight_log, calibrated):
    """The held-out ramp rides its ceiling (a motor at full duty for 5.9 s on a 3.2 V
    battery, the real drone climbing at about 1.3 % above its weight). On the trim's reading
    (``--trim``: the weak motor at full duty where the real one was) its replay on the
    split's training curve is 0.97 m off at x1.02 of the curve and 0.15 m at x1.03 (bounds
    0.5 and 0.2 m), and falls away at x0.97 (> 1 m): the flight hangs on its thrust to about
    half a per cent, a fifth of the flights' spread (2.4 %), which no curve fitted on other
    flights knows. On the centre-of-mass reading (the default) the four motors share the
    ceiling and no level within +-4 % brings it nearer than 0.25 m (0.26-0.35 m)."""
    rec = read_log(flight_log(RAMP))
    near = thrust_envelope(rec, calibrated, 0.03, trim=True)
    assert near.position_rmse_m[1] < 0.2 and near.position_rmse_m[0] > 1.0
    assert thrust_envelope(rec, calibrated, 0.02, trim=True).position_rmse_m[1] > 0.5
    com = thrust_envelope(rec, calibrated, 0.04)
    assert min(com.nominal_m, *com.position_rmse_m) > 0.25


def test_the_replay_command_takes_the_envelopes_spread(
    firmware, flight_log, calibrated, tmp_path, capsys
):
    """``--spread F`` sets the envelope's scales to 1 -+ F; without ``--thrust-envelope``, or
    outside (0, 0.5), it exits 2 with one line naming it."""
    log = str(flight_log(QUIET))
    calibrated.write(tmp_path / "v.json")
    args = ["replay", log, "--vehicle", str(tmp_path / "v.json")]
    assert main([*args, "--thrust-envelope", "--spread", "0.03", "--json"]) == 0
    env = json.loads(capsys.readouterr().out)["thrust_envelope"]
    assert env["spread"] == 0.03 and env["scales"] == pytest.approx([0.97, 1.03], abs=1e-12)
    for bad, says in (
        (["--spread", "0.03"], "--spread goes with"),
        (["--thrust-envelope", "--spread", "0.7"], "thrust spread 0.7"),
    ):
        assert main([*args, *bad]) == 2
        err = capsys.readouterr().err.strip()
        assert says in err and "\n" not in err
