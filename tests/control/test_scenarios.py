"""The scenario set and its runner (control.scenarios): what it draws, that each scenario's
factors reach the flight, and the verdict on a safe and an unsafe trajectory."""

from __future__ import annotations

import json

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


def test_a_gentle_trajectory_is_flight_ready_and_a_fast_one_is_not(capsys):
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
    # the command line says the same and exits 1
    args = ["certify", "lab_maze_1", "--kind", "min-snap", "--optimize-time"]
    assert main([*args, "--trackable-by", "none", "--json"]) == 1
    out = json.loads(capsys.readouterr().out)
    assert out["flight_ready"] is False and not out["worst"]["keeps_margin"]


def test_certify_refuses_a_bad_margin():
    w = load_world("empty_room")
    with pytest.raises(ControlError, match="margin"):
        certify(make_trajectory(w).trajectory, w, ScenarioSpec(samples=0), margin=-1.0)
    assert np.isfinite(ScenarioSpec().max_latency)
