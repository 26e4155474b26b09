"""The scenario set and its runner (control.scenarios): what it draws, that each scenario's
factors reach the flight, and the verdict on a safe and an unsafe trajectory."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from quadlab.control import CRAZYFLIE, ControlError
from quadlab.control.scenarios import Scenario, ScenarioSpec, certify
from quadlab.experiments.cli import main
from quadlab.experiments.pipeline import make_trajectory
from quadlab.maps import load_world


def test_the_set_holds_nominal_each_end_and_the_draws():
    spec = ScenarioSpec(setups=("report", "offboard:report", "onboard:lee"), samples=3)
    scen = spec.scenarios()
    # per setup: nominal, 6 single-factor ends, the direct rate or the offboard latency end,
    # and 3 drawn ones
    assert len(scen) == 3 * (1 + 6 + 3) + 2
    lee = [s for s in scen if s.setup == "onboard:lee"]
    assert {s.motor_time_constant for s in lee} >= {0.03, 0.08}
    assert {s.mass_error for s in lee} >= {-0.05, 0.05}
    assert all(s.latency == 0 for s in lee)  # latency is the offboard link's
    off = [s for s in scen if s.setup == "offboard:report"]
    assert max(s.latency for s in off) == pytest.approx(0.02)
    direct = [s for s in scen if s.setup == "report"]
    assert {s.rate for s in direct} == {100.0, 500.0}
    drawn = [s for s in scen if s.gust_std > 0]
    assert len(drawn) == 9 and all(s.position_noise == 0.002 for s in drawn)
    assert all(abs(s.thrust_error) <= 0.05 for s in drawn)
    assert spec.scenarios() == scen  # seeded


def test_a_scenarios_factors_reach_its_flight():
    s = Scenario(
        "offboard:report",
        latency=0.015,
        mass_error=-0.04,
        thrust_error=0.03,
        motor_time_constant=0.05,
        gust_std=0.3,
        position_noise=0.002,
        seed=9,
    )
    w = load_world("lab_maze_1")
    job = s.job(object(), w, CRAZYFLIE)
    assert job["setup"].loop == "offboard" and job["setup"].link.latency == 0.015
    assert job["vehicle"].motor_time_constant == 0.05 and job["model"] == CRAZYFLIE
    d = job["disturbances"]
    assert d.mass_error == -0.04 and d.thrust_scale == (1.03,) * 4
    assert (d.gust_std, d.position_noise, d.seed) == (0.3, 0.002, 9)
    assert "link 15 ms" in s.label and "motor 50 ms" in s.label


def test_typos_and_bad_ranges_are_named(tmp_path, capsys):
    with pytest.raises(ControlError, match="unknown key 'setpus'"):
        ScenarioSpec.from_dict({"setpus": ["report"]}, "s.json")
    with pytest.raises(ControlError, match="unknown loop 'mellinger'"):
        ScenarioSpec.from_dict({"setups": ["mellinger:report"]})
    with pytest.raises(ControlError, match=r"scenarios.rates"):
        ScenarioSpec.from_dict({"rates": [50]})
    with pytest.raises(ControlError, match=r"motor_time_constant"):
        ScenarioSpec.from_dict({"motor_time_constant": [0.08, 0.03]})
    f = tmp_path / "typo.json"
    f.write_text(json.dumps({"setups": ["report"], "max_latncy": 0.01}))
    assert main(["certify", "lab_maze_1", "--scenarios", str(f)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown key 'max_latncy'" in err


def test_a_gentle_trajectory_is_flight_ready_and_a_fast_one_is_not(capsys, tmp_path):
    """Constant velocity at 0.5 m/s on the lab leg keeps 0.25 m in every scenario; the
    optimised trajectory without the tracking search does not: RotorPy's law (no angular
    feedforward) cuts its corners, and the certificate names a failing scenario as worst."""
    w = load_world("lab_maze_1")
    spec = ScenarioSpec(setups=("report", "rotorpy"), samples=2)
    slow = make_trajectory(w, "constant-velocity", speed=0.5).trajectory
    ok = certify(slow, w, spec)
    assert ok.flight_ready and ok.worst.keeps(0.25) and ok.worst.min_clearance >= 0.25
    assert ok.worst.min_clearance == min(r.min_clearance for r in ok.results)
    fast = make_trajectory(w, "min-snap", optimize_time=True).trajectory
    bad = certify(fast, w, spec)
    assert not bad.flight_ready and not bad.worst.keeps(0.25)
    assert bad.worst.scenario.setup == "rotorpy" and bad.worst.min_clearance < 0.25
    doc = bad.as_dict()
    assert doc["scenarios"] == len(spec.scenarios()) == len(doc["rows"])
    # the command line says the same and exits 1 (RotorPy's SE3Control is named in the
    # set's file: the default set is the lab's loops)
    (tmp_path / "set.json").write_text(json.dumps({"setups": ["report", "rotorpy"]}))
    args = ["certify", "lab_maze_1", "--kind", "min-snap", "--optimize-time"]
    args += ["--scenarios", str(tmp_path / "set.json")]
    assert main([*args, "--trackable-by", "none", "--json"]) == 1
    out = json.loads(capsys.readouterr().out)
    assert out["flight_ready"] is False and not out["worst"]["keeps_margin"]


def test_certify_refuses_a_bad_margin():
    w = load_world("empty_room")
    with pytest.raises(ControlError, match="margin"):
        certify(make_trajectory(w).trajectory, w, ScenarioSpec(samples=0), margin=-1.0)
    with pytest.raises(ControlError, match="goal must be 3 finite numbers"):
        certify(make_trajectory(w).trajectory, w, ScenarioSpec(samples=0), goal=[0.0, np.nan])
    assert np.isfinite(ScenarioSpec().max_latency)


def test_a_flight_that_ends_away_from_the_goal_asked_for_does_not_reach_it():
    # the trajectory's end is reached; a goal asked for 0.3 m above it is not, and one
    # 0.05 m beside it is (GOAL_TOLERANCE 0.1 m from the flights' last positions, which
    # sag or rise up to 5.8 cm with the set's mass and thrust errors)
    w = load_world("empty_room")
    traj = make_trajectory(w).trajectory
    end = np.asarray(traj.evaluate(traj.duration))[:3]
    spec = ScenarioSpec(setups=("report",), samples=0)
    assert certify(traj, w, spec, processes=1).flight_ready
    far = certify(traj, w, spec, processes=1, goal=end + np.array([0.0, 0.0, 0.3]))
    assert not far.flight_ready and not any(r.reached_goal for r in far.results)
    assert certify(traj, w, spec, processes=1, goal=end + np.array([0.0, 0.05, 0.0])).flight_ready


def test_shortfalls_are_found_where_the_flight_missed_and_on_its_piece():
    # a two-piece straight reference along x at y = 0 past a block whose face is at y = 0.5;
    # a made-up flight that drifts 0.3 m towards the block near x = 3 (on the second piece)
    # misses a 0.25 m margin by 0.05 m there, and its cross-track error is 0.3 m on that
    # piece only; a flight that stays on the line keeps it everywhere
    from quadlab.control.scenarios import Certificate, ScenarioResult
    from quadlab.maps import World
    from quadlab.trajopt.trajectory import PiecewisePolynomial

    world = World(
        np.array([0.0, 5.0, -2.0, 2.0, 0.0, 2.0]),
        np.array([[2.5, 3.5, 0.5, 1.0, 0.0, 2.0]]),
        start=np.array([0.5, 0.0, 1.0]),
        goal=np.array([4.5, 0.0, 1.0]),
    )
    coeffs = np.zeros((2, 2, 4))
    coeffs[0, 0, :3], coeffs[0, 1, 0] = [0.5, 0.0, 1.0], 1.0
    coeffs[1, 0, :3], coeffs[1, 1, 0] = [2.5, 0.0, 1.0], 1.0
    ref = PiecewisePolynomial(np.array([0.0, 2.0, 4.0]), coeffs)
    t = np.linspace(0.0, 4.0, 401)
    on_line = np.asarray(ref.evaluate(t))[:, :3]
    drift = on_line.copy()
    drift[:, 1] = 0.3 * np.exp(-(((drift[:, 0] - 3.0) / 0.2) ** 2))
    good = ScenarioResult(Scenario(), "completed", 4.0, 0.5, True, True, t, on_line)
    bad = ScenarioResult(Scenario(seed=1), "completed", 4.0, 0.2, True, True, t, drift)
    cert = Certificate(0.25, [good, bad], world)
    assert not cert.flight_ready and cert.worst is bad
    short = cert.piece_shortfall(ref)
    assert short[1] == pytest.approx(0.05, abs=1e-3) and short[0] < 0
    assert bad.worst_time(world, 0.25) == pytest.approx(2.5, abs=0.02)  # x = 3 at t = 2.5
    dev = cert.piece_deviation(ref)
    assert dev[1] == pytest.approx(0.3, abs=2e-3) and dev[0] < 0.01
    assert Certificate(0.25, [good], world).piece_shortfall(ref).max() < 0
    # leaving the room counts too: 0.1 m through the far wall
    out = on_line.copy()
    out[-1] = [5.1, 0.0, 1.0]
    left = ScenarioResult(Scenario(), "completed", 4.0, 0.5, False, True, t, out)
    assert left.shortfall(world, 0.25)[-1] == pytest.approx(0.1)
    assert Certificate(0.25, [left], world).piece_shortfall(ref)[1] == pytest.approx(0.1)
    # ... and what it needs is that plus the room its nearest reference point (the goal,
    # 0.5 m from the far wall) had: 0.6 m on the second piece, none elsewhere nor for the
    # flights that stayed inside
    need = Certificate(0.25, [left], world).piece_need(ref)
    assert need[1] == pytest.approx(0.6, abs=1e-9) and need[0] == -np.inf
    assert np.all(cert.piece_need(ref) == -np.inf)
    assert Certificate(0.25, [left]).as_dict()["worst"]["worst_time"] is None
    with pytest.raises(ControlError, match="no world"):
        Certificate(0.25, [left]).piece_shortfall(ref)
    with pytest.raises(ControlError, match="no world"):
        Certificate(0.25, [left]).piece_need(ref)
    # the worst slack, the least any sample keeps beyond the margin and inside the room: the
    # good flight keeps 0.5 m from the block (0.25 beyond the margin) and 0.5 m from the end
    # walls; the drifting one misses by 0.05 m, the one through the wall by 0.1 m
    assert Certificate(0.25, [good], world).worst_slack() == pytest.approx(0.25, abs=1e-9)
    assert cert.worst_slack() == pytest.approx(-0.05, abs=1e-3)
    assert Certificate(0.25, [good, left], world).worst_slack() == pytest.approx(-0.1)
    with pytest.raises(ControlError, match="no world"):
        Certificate(0.25, [left]).worst_slack()


def test_setup_lists_parse_as_the_command_line_takes_them():
    from quadlab.control.scenarios import default_setups, parse_setups

    assert parse_setups(None) == default_setups()
    assert parse_setups(" None ") == ()
    assert parse_setups("report, onboard:mellinger,,") == ("report", "onboard:mellinger")


def test_a_tracking_scale_judges_each_flight_that_many_times_as_far_off_its_path():
    """With ``tracking_scale`` k every flight is judged with its cross-track error (its
    offset from the nearest point of the reference path) k times larger
    (``judged_positions``): its positions are exactly that, its clearance the exact
    polyline clearance of them (no more than the flown path's) and the room judged on them;
    k = 1 leaves the flight as flown, and k outside [1, 5] is named."""
    from quadlab.control.cross_track import cross_track
    from quadlab.control.scenarios import judged_positions
    from quadlab.control.simulator import reference_rows

    w = load_world("window_wall")
    traj = make_trajectory(w).trajectory
    spec = ScenarioSpec(setups=("report",), samples=0, mass_error=0.0, thrust_error=0.0)
    plain = certify(traj, w, spec, processes=1).results[0]
    k = 3.0
    judged = certify(traj, w, replace(spec, tracking_scale=k), processes=1).results[0]
    path = reference_rows(traj, plain.t)[:, 0:3]
    off = cross_track(plain.positions, path)
    np.testing.assert_allclose(judged.positions, plain.positions + (k - 1) * off, atol=1e-12)
    # the scaled offset is k times the flown one from the same path points
    np.testing.assert_allclose(judged.positions - (plain.positions - off), k * off, atol=1e-12)
    dev = np.linalg.norm(off, axis=1).max()
    assert 0.05 < dev < 0.3  # the report loop off the default trajectory (measured 0.195 m)
    expect = min(plain.min_clearance, w.path_clearance(judged.positions))
    assert judged.min_clearance == pytest.approx(expect, abs=1e-12)
    assert judged.min_clearance < plain.min_clearance
    assert judged.inside_room == bool(np.all(w.contains(judged.positions)))
    assert judged_positions(plain.positions, path, 1.0) is plain.positions
    for bad in (0.9, 5.5, float("nan"), True):
        with pytest.raises(ControlError, match=r"scenarios.tracking_scale: expected a number"):
            ScenarioSpec(tracking_scale=bad)


def test_the_cross_track_error_is_the_offset_from_the_nearest_point_of_the_path():
    """On a densely sampled straight path along x, a point's cross-track error is its
    offset perpendicular to the path, whatever its lag along it; random points, 1 mm."""
    from quadlab.control.cross_track import cross_track

    rng = np.random.default_rng(3)
    path = np.column_stack([np.linspace(0, 10, 10001), np.zeros(10001), np.ones(10001)])
    p = np.column_stack([rng.uniform(1, 9, 200), rng.normal(0, 0.2, 200), rng.normal(1, 0.2, 200)])
    off = cross_track(p, path)
    np.testing.assert_allclose(off[:, 1:], p[:, 1:] - [0.0, 1.0], atol=1e-12)
    assert np.abs(off[:, 0]).max() <= 5e-4
    assert cross_track(np.zeros((0, 3)), path).shape == (0, 3)
