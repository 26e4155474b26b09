"""Flight-ready trajectories: the certify-and-tighten loop, the budget calibration's fit,
the calibrated budgets' combination, and the corridor's end boxes."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from quadlab.control.budgets import CALIBRATED, budget_for
from quadlab.control.errors import ControlError
from quadlab.control.scenarios import ScenarioResult, ScenarioSpec
from quadlab.control.simulator import GOAL_TOLERANCE
from quadlab.experiments.flight_ready import (
    ARRIVAL_DECAY,
    ARRIVAL_DRIFT,
    ARRIVAL_EXPONENT,
    TIGHTEN_STEP,
    NotFlightReadyError,
    _problem,
    _tightened,
    arrival_drift,
    arrival_floor,
    corridor_for,
    flight_ready_trajectory,
)
from quadlab.experiments.scripts.calibrate_budget import fit_envelope, piece_features
from quadlab.maps import load_world
from quadlab.trajopt import TrajoptError
from quadlab.trajopt.corridor import is_free, with_end_boxes
from quadlab.trajopt.limits import DynamicLimits
from quadlab.trajopt.spatiotemporal import CorridorSolution, TrackingBudget
from quadlab.trajopt.trajectory import PiecewisePolynomial
from quadlab.trajopt.verify import verify_trajectory


@settings(max_examples=40, deadline=None)
@given(st.integers(3, 40), st.integers(0, 2**31 - 1))
def test_the_budget_fit_is_the_least_upper_envelope(n, seed):
    # every observation is covered (1e-9 m), and no gain can be lowered by 1 % without
    # uncovering one (the envelope is tight)
    rng = np.random.default_rng(seed)
    F = piece_features(rng.uniform(0, 150, n), rng.uniform(0, 15, n))
    obs = F @ np.array([0.03, 4e-4, 6e-3]) + rng.uniform(-0.02, 0.02, n)
    obs = np.maximum(obs, 0.0)
    g = fit_envelope(F, obs)
    assert np.all(g >= 0)
    assert np.all(F @ g >= obs - 1e-9)
    assert np.sum(F @ g) <= np.sum(F @ np.array([0.05, 4e-4, 6e-3])) + 1e-9  # a cover
    for k in range(3):
        if g[k] > 1e-6:
            lower = g.copy()
            lower[k] *= 0.99
            assert np.any(F @ lower < obs - 1e-12)


def test_piece_features_include_the_previous_piece():
    F = piece_features(np.array([10.0, 2.0, 5.0]), np.array([1.0, 3.0, 2.0]))
    np.testing.assert_array_equal(F, [[1, 10, 1], [1, 10, 3], [1, 5, 3]])


def test_budget_for_takes_every_fields_largest_value():
    b = budget_for(("report", "onboard:mellinger"))
    r, m = CALIBRATED["direct:report"], CALIBRATED["onboard:mellinger"]
    assert b.floor == max(r.floor, m.floor)
    assert b.jerk_gain == max(r.jerk_gain, m.jerk_gain)
    assert b.accel_gain == max(r.accel_gain, m.accel_gain)
    with pytest.raises(ControlError, match="at least one"):
        budget_for(())
    with pytest.raises(ControlError, match="cannot fly the onboard loop"):
        budget_for(("onboard:pid-typo",))


@pytest.mark.parametrize("name", ["lab_maze_1", "lab_maze_2"])
def test_end_boxes_leave_the_endpoints_room_and_keep_the_margin(name):
    # lab_maze_1's start and lab_maze_2's goal lie on a face of the path's own boxes; the
    # end boxes give them at least 0.1 m, keep the margin and overlap their neighbours
    w = load_world(name)
    _, joins, boxes = corridor_for(w, 0.25)
    for point, box in ((w.start, boxes[0]), (w.goal, boxes[-1])):
        room = min(np.min(point - box[0::2]), np.min(box[1::2] - point))
        assert room >= 0.1
    assert all(is_free(b, w, 0.25) for b in boxes)
    lo = np.maximum(boxes[:-1, 0::2], boxes[1:, 0::2])
    hi = np.minimum(boxes[:-1, 1::2], boxes[1:, 1::2])
    assert np.all(hi - lo > 0)
    assert np.all((joins >= lo - 1e-12) & (joins <= hi + 1e-12))
    # nothing is added when the end box would not leave more room
    _, b2 = with_end_boxes(w, joins, boxes, w.start, w.goal, 0.25)
    assert len(b2) == len(boxes)


def test_tightening_asks_each_short_piece_for_its_shortfall():
    # piece 1 fell 0.02 m short with a gain part of 0.04 m: its gain factor grows so the same
    # jerk and acceleration predict 0.02 + TIGHTEN_STEP more, and so does piece 0's, which
    # leads into it; piece 2, without a gain part, gets its shortfall through its extra
    bud = TrackingBudget(0.01, 1e-4, 1e-3, scale=(1.0, 1.0, 1.0))
    out = _tightened(bud, np.array([-0.1, 0.02, 0.03]), np.array([0.03, 0.05, 0.01]))
    f = (0.04 + 0.02 + TIGHTEN_STEP) / 0.04  # piece 0 too: it leads into piece 1
    np.testing.assert_allclose(out.scale, [f, f, 1.0])
    np.testing.assert_allclose(out.extra, [0.0, 0.0, 0.03 + TIGHTEN_STEP])


def test_tightening_asks_the_arrival_that_left_the_room_for_its_room_too():
    # the last piece's flights left the room 0.02 m beyond a wall its reference kept 0.4 m
    # from (need 0.42 m against the 0.05 m predicted): it is asked for need - predicted +
    # TIGHTEN_STEP (and so is piece 1, which leads into it); piece 1's own need is not
    # counted (it is not the arrival): its shortfall alone
    bud = TrackingBudget(0.01, 1e-4, 1e-3)
    predicted = np.full(3, 0.05)
    need = np.array([-np.inf, 0.5, 0.42])
    out = _tightened(bud, np.array([-0.1, 0.03, 0.02]), predicted, need)
    f1 = (0.04 + 0.03 + TIGHTEN_STEP) / 0.04
    f2 = (0.04 + 0.42 - 0.05 + TIGHTEN_STEP) / 0.04
    np.testing.assert_allclose(out.scale, [f1, f2, f2])


def _resting(durations: list[float], end: list[float]) -> CorridorSolution:
    """A solution whose pieces rest at ``end`` (only its timing matters here)."""
    T = np.asarray(durations)
    coeffs = np.zeros((len(T), 8, 4))
    coeffs[:, 0, :3] = end
    traj = PiecewisePolynomial(np.concatenate([[0.0], np.cumsum(T)]), coeffs)
    z = np.zeros(len(T))
    return CorridorSolution(traj, T, z, z, z, 0.0, 0, 0.0)


@pytest.mark.parametrize(
    ("drift", "slowed"), [(0.14, True), (GOAL_TOLERANCE + 1e-3, True), (0.095, False)]
)
def test_the_arrival_rule_slows_only_an_arrival_that_settles_outside_the_tolerance(drift, slowed):
    # the nominal flight strays `drift` from the end 0.2 s after it: beyond the goal
    # tolerance every piece is asked for (d / ARRIVAL_DRIFT)^(w / ARRIVAL_EXPONENT) times
    # its duration, w = exp(-ARRIVAL_DECAY x the time from its end to the trajectory's);
    # within it, and for a drift that is not a number (nan), nothing
    spec = ScenarioSpec(setups=("report",))
    end = [1.0, 2.0, 1.2]
    sol = _resting([0.6, 0.3, 0.4], end)
    t = np.linspace(0.0, 2.5, 251)
    pos = np.tile(end, (len(t), 1))
    pos[np.argmin(np.abs(t - 1.5)), 0] += drift
    pos[np.argmin(np.abs(t - 1.0)), 0] += 1.0  # (before the end: not the arrival's)
    nominal = ScenarioResult(spec.scenarios()[0], "completed", 1.0, 1.0, True, True, t, pos)
    assert arrival_drift(nominal, sol.trajectory) == pytest.approx(drift, abs=1e-12)
    got = arrival_floor(sol, arrival_drift(nominal, sol.trajectory))
    assert arrival_floor(sol, float("nan")) is None
    if not slowed:
        assert got is None
        return
    before_end = np.array([0.7, 0.4, 0.0])
    w = np.exp(-ARRIVAL_DECAY * before_end)
    np.testing.assert_allclose(
        got, sol.durations * (drift / ARRIVAL_DRIFT) ** (w / ARRIVAL_EXPONENT), rtol=1e-12
    )
    assert np.all(got >= sol.durations)


def test_a_tightened_budget_that_no_longer_fits_its_box_is_named():
    w = load_world("lab_maze_1")
    boxes = np.array([[0, 1, 0, 1, 0, 1], [0.5, 2, 0, 0.3, 0, 1.0]])
    start, goal = np.array([0.5, 0.5, 0.5]), np.array([1.5, 0.15, 0.5])
    tight = TrackingBudget(0.05, extra=(0.0, 0.11))
    with pytest.raises(NotFlightReadyError, match=r"no longer fits the corridor: box 1 .* thin"):
        _problem(w, boxes, start, goal, DynamicLimits(), tight)
    with pytest.raises(TrajoptError, match="thin") as err:  # untightened: the plain error
        _problem(w, boxes, start, goal, DynamicLimits(), TrackingBudget(0.2))
    assert not isinstance(err.value, NotFlightReadyError)


def test_lab_maze_1_is_flight_ready_across_the_report_controllers_scenarios():
    # certified: every scenario of the report controller's set (100 and 500 Hz, mass and
    # thrust +-5 %, motor lag 30-80 ms, gusts, noise) keeps 0.25 m and the room; the
    # trajectory itself keeps the margin plus its smallest budget (1e-6 m), and it is no
    # slower than 2x the unbudgeted optimum measured here (1.94 s)
    w = load_world("lab_maze_1")
    spec = ScenarioSpec(setups=("report",))
    r = flight_ready_trajectory(w, 0.25, spec=spec)
    assert r.certificate.flight_ready
    assert all(res.keeps(0.25) for res in r.certificate.results)
    assert len(r.certificate.results) == len(spec.scenarios())
    traj = r.solution.trajectory
    assert verify_trajectory(w, traj, 0.25).min_clearance >= 0.25 + r.solution.budget.min() - 1e-6
    assert traj.duration <= 2 * 1.94
    assert r.rounds and r.rounds[-1].flight_ready
    assert r.summary()["flight_ready"] is True


def test_the_arrival_rule_makes_lab_maze_1s_nominal_flight_settle_before_the_end(monkeypatch):
    # without the rule the nominal flight (report's controller, direct loop, 500 Hz) is
    # still 0.150 m from the end when the trajectory ends and is timed by its settling,
    # 1.80 s for a 1.55 s trajectory; with it the arrival is slowed, the flight stays
    # within the goal tolerance once the trajectory has ended, so it is there before the
    # reference ends (measured: 0.077 m, 1.50 s for 1.71 s), in the same single round
    import quadlab.experiments.flight_ready as fr

    w = load_world("lab_maze_1")
    spec = ScenarioSpec(setups=("report",))
    r = flight_ready_trajectory(w, 0.25, spec=spec)
    traj = r.solution.trajectory
    nominal = r.certificate.results[0]
    assert nominal.scenario == spec.scenarios()[0] and len(r.rounds) == 1
    assert r.summary()["arrival_drift"] == arrival_drift(nominal, traj) <= GOAL_TOLERANCE
    assert r.rounds[0].drift == r.summary()["arrival_drift"]
    assert r.summary()["nominal_flight_time"] == nominal.flight_time <= traj.duration
    monkeypatch.setattr(fr, "ARRIVAL_ROUNDS", 0)
    off = flight_ready_trajectory(w, 0.25, spec=spec)
    late = off.certificate.results[0]
    assert off.rounds[0].drift > GOAL_TOLERANCE
    assert late.flight_time > off.solution.trajectory.duration
    assert nominal.flight_time <= late.flight_time - 0.2


def test_an_arrival_that_cannot_be_slowed_returns_the_certified_round(monkeypatch):
    # lab_maze_1's first round is flight-ready with its nominal flight straying 0.150 m
    # after the end; when the slower arrival cannot be solved, that certified round comes
    # back (never an uncertified trajectory, never an error for a performance rule)
    import quadlab.experiments.flight_ready as fr
    from quadlab.trajopt import SolverError

    solve = fr.solve_corridor
    calls = []

    def failing_second(*args, **kwargs):
        calls.append(kwargs.get("durations"))
        if len(calls) > 1:
            raise SolverError("the corridor problem did not converge (test)")
        return solve(*args, **kwargs)

    monkeypatch.setattr(fr, "solve_corridor", failing_second)
    w = load_world("lab_maze_1")
    r = flight_ready_trajectory(w, 0.25, spec=ScenarioSpec(setups=("report",)))
    assert len(calls) == 2 and len(r.rounds) == 1
    assert r.certificate.flight_ready and r.rounds[0].drift > GOAL_TOLERANCE
    assert r.solution.trajectory.duration == r.rounds[0].duration


def test_a_passing_round_with_centimetres_to_spare_is_refined_towards_the_failing_one():
    # lab_maze_3 across report and RotorPy's SE3Control: the tightening round overshoots
    # (the round that passes keeps 7 cm beyond the margin and the room, more than
    # REFINE_SLACK); the refinement's rounds lie between the last failing budget and the
    # passing one, and what comes back is the fastest certified round, faster than the
    # first that passed (measured: 6.65 s -> 6.04 s)
    w = load_world("lab_maze_3")
    r = flight_ready_trajectory(w, 0.25, spec=ScenarioSpec(setups=("report", "rotorpy")))
    ready = [k for k, x in enumerate(r.rounds) if x.flight_ready]
    first = ready[0]
    assert first > 0 and not r.rounds[first - 1].flight_ready
    assert first + 1 < len(r.rounds) <= first + 1 + 2  # refinements=2
    assert r.certificate.flight_ready and all(x.keeps(0.25) for x in r.certificate.results)
    duration = r.solution.trajectory.duration
    assert duration == min(r.rounds[k].duration for k in ready)
    assert duration < r.rounds[first].duration - 0.1
    assert r.certificate.worst_slack() >= 0.0
    assert verify_trajectory(w, r.solution.trajectory, 0.25).ok


def test_a_loop_that_cannot_settle_is_a_named_error():
    # the firmware's Lee controller has no position integral: 8 % more or less mass than it believes
    # leaves it hovering about 0.11 m off, beyond the goal tolerance (0.1 m), on any
    # trajectory; every flight keeps the margin, so a tighter budget cannot help and the
    # loop says so in its first round instead of tightening
    pytest.importorskip("cffirmware")
    w = load_world("lab_maze_1")
    spec = ScenarioSpec(setups=("onboard:lee",), samples=0, mass_error=0.08, thrust_error=0.0)
    with pytest.raises(
        NotFlightReadyError, match=r"onboard:lee, mass [+-]8\.0% timed_out.*cannot help"
    ):
        flight_ready_trajectory(w, 0.25, spec=spec, rounds=3)


def test_a_goal_no_hover_fits_is_named_before_any_round(shared_map):
    # maze_2022_2 at a 0.29 m margin: the hover 5.8 cm below the goal keeps 0.243 m, and no
    # end point within the 4.2 cm the goal tolerance leaves has 0.29 m over the hover range
    from quadlab.experiments.flight_ready import hover_goal

    w = load_world(shared_map("maze_2022_2.json"))
    spec = ScenarioSpec(setups=("report",))
    with pytest.raises(NotFlightReadyError, match=r"no room for the scenarios' hovers.*0\.243 m"):
        hover_goal(w, w.goal, 0.29, spec)
    # the goal asked for has the room at 0.2 m, and the set without a modelled loop has no
    # hover range
    np.testing.assert_array_equal(hover_goal(w, w.goal, 0.2, spec), w.goal)
    lee = ScenarioSpec(setups=("onboard:lee",), samples=0)
    np.testing.assert_array_equal(hover_goal(w, w.goal, 0.25, lee), w.goal)
    # a set that judges offsets 1.62 times larger (the calibrated drone's tracking scale)
    # needs room for 1.62 x 5.77 = 9.3 cm of sag (8.9 cm of rise): at 0.25 m there is none
    judged = ScenarioSpec(setups=("report",), tracking_scale=1.62)
    with pytest.raises(NotFlightReadyError, match=r"9\.3 cm below and 8\.9 cm above"):
        hover_goal(w, w.goal, 0.25, judged)
    assert hover_goal(w, w.goal, 0.25, spec)[2] > w.goal[2]  # at scale 1 it has the room


def test_a_goal_without_room_for_the_hover_ends_just_above_it(shared_map):
    # maze_2022_2's goal is 0.301 m above a block, and the report controller (PD) hovers
    # 5.77 cm below its setpoint with 5 % less thrust (control.hover): the trajectory ends
    # 1.2 cm higher (margin + 5 mm for the whole hover range), every scenario keeps the
    # margin, and the hovers stay within the goal tolerance of the goal asked for; the
    # nominal flight settles within 0.1 m of its end no later than the 1.44 s
    # (1.434 s here, as ``quadlab fly`` counts it), and of the goal asked for by 1.45 s
    from quadlab.control.hover import hover_range
    from quadlab.control.loops import fly
    from quadlab.control.simulator import GOAL_TOLERANCE, time_at_goal
    from quadlab.experiments.flight_ready import HOVER_ALLOWANCE

    w = load_world(shared_map("maze_2022_2.json"))
    spec = ScenarioSpec(setups=("report",))
    r = flight_ready_trajectory(w, 0.25, spec=spec)
    traj = r.solution.trajectory
    end = np.asarray(traj.evaluate(traj.duration))[:3]
    below, above = hover_range(spec.scenarios())
    shift = end - w.goal
    np.testing.assert_allclose(shift[:2], 0.0, atol=1e-9)
    assert shift[2] == pytest.approx(0.25 + HOVER_ALLOWANCE + below - 0.301, abs=1e-3)
    assert shift[2] + above <= GOAL_TOLERANCE
    assert r.certificate.flight_ready and r.certificate.worst.min_clearance >= 0.25
    assert r.summary()["goal"] == pytest.approx(end.tolist(), abs=1e-9)
    log = fly(traj, w)
    assert log.flight_time <= 1.44
    assert time_at_goal(log.t, log.positions, np.asarray(w.goal)) <= 1.45


@pytest.mark.slow
@pytest.mark.parametrize("name", ["test_maze", "maze_2022_1"])
def test_shared_maps_are_flight_ready_or_say_why(shared_map, name):
    # the course and the lab legs through the command's chain: certified across the direct
    # loop's controllers (every scenario keeps 0.25 m, stays in the room and reaches the
    # goal), at most 31 pieces, within 3x the point-mass limit; and RotorPy's own
    # SE3Control in RotorPy's own simulator at its default 100 Hz (the failures)
    # keeps the margin inside the room and ends within 0.1 m of the goal
    from quadlab.control.rotorpy_adapter import fly_in_rotorpy
    from quadlab.experiments.pipeline import make_trajectory

    w = load_world(shared_map(f"{name}.json"))
    res = make_trajectory(
        w, "min-snap", optimize_time=True, trackable_by=("report", "rotorpy"), point_mass=True
    )
    s = res.summary()
    assert res.kind == "min-snap-flight-ready" and s["flight_ready"] and res.check.ok
    assert s["scenarios"] == 24 and s["worst_clearance"] >= 0.25
    assert res.trajectory.num_segments <= 31
    assert 1.0 < s["duration_over_point_mass"] <= 3.0
    for rate in (100.0, 500.0):
        x = fly_in_rotorpy(res.trajectory, w, sim_rate=rate, safety_margin=0.0)["state"]["x"]
        assert w.segment_clearance(x[:-1], x[1:]).min() >= 0.25, rate
        assert np.all(w.contains(x)) and np.linalg.norm(x[-1] - w.goal) < 0.1, rate


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(6, 26))
def test_more_generated_lab_mazes_are_flight_ready(seed):
    # half the 50 in the suite (seeds 0-5 below through the pipeline, with the
    # point-mass limit; all 50: python3 -m quadlab.experiments.scripts.generated_mazes --seeds 50
    # --setups report), here through the loop itself: certified across the report
    # controller's 12 scenarios, every flight keeping 0.25 m and the room, within 31
    # pieces, the trajectory keeping the margin by the margin rule
    from quadlab.maps.generate import lab_maze

    w = lab_maze(seed)
    # one process each: xdist already runs the seeds on both cores
    r = flight_ready_trajectory(w, 0.25, spec=ScenarioSpec(setups=("report",)), processes=1)
    assert r.certificate.flight_ready and len(r.certificate.results) == 12
    assert min(x.min_clearance for x in r.certificate.results) >= 0.25
    assert all(x.inside_room for x in r.certificate.results)
    assert r.solution.trajectory.num_segments <= 31
    assert verify_trajectory(w, r.solution.trajectory, 0.25).ok


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(6))
def test_generated_lab_mazes_are_flight_ready(seed):
    # every generated maze has a 0.3 m route by construction, so every one must give a
    # flight-ready trajectory across the report controller's scenarios (the 50-maze study
    # with RotorPy's controller too: python3 -m quadlab.experiments.scripts.generated_mazes),
    # within 31 pieces and 3x the point-mass limit through its corridor
    from quadlab.experiments.pipeline import make_trajectory
    from quadlab.maps.generate import lab_maze

    w = lab_maze(seed)
    res = make_trajectory(
        w, "min-snap", optimize_time=True, trackable_by=("report",), point_mass=True
    )
    s = res.summary()
    assert s["flight_ready"] and s["worst_clearance"] >= 0.25 and res.check.ok
    assert res.trajectory.num_segments <= 31
    assert 1.0 < s["duration_over_point_mass"] <= 3.0
