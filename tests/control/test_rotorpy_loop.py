"""quadlab trajectories in RotorPy's simulator, and quadlab's controller in RotorPy's loop."""

from __future__ import annotations

import numpy as np
import pytest
from quadlab.control import SE3Controller, simulate
from quadlab.maps import load_world
from quadlab.planners import plan
from quadlab.trajopt import min_snap


@pytest.fixture(scope="module")
def leg():
    w = load_world("lab_maze_1")
    return w, min_snap(plan(w, shortcut=True).path, speed=1.0)


def test_quadlab_trajectory_flies_in_rotorpy_with_its_own_controller(leg):
    from quadlab.control.rotorpy_adapter import fly_in_rotorpy

    w, tr = leg
    res = fly_in_rotorpy(tr, w, sim_rate=200.0)
    x = res["state"]["x"]
    np.testing.assert_allclose(x[-1], w.goal, atol=0.05)
    assert w.clearance(x).min() >= 0.25
    assert "COLLISION" not in str(res["exit"]).upper()


def test_quadlab_controller_in_rotorpy_loop_matches_quadlab_simulator(leg):
    from quadlab.control.rotorpy_adapter import fly_in_rotorpy

    w, tr = leg
    res = fly_in_rotorpy(tr, w, controller=SE3Controller(), sim_rate=200.0)
    theirs = res["state"]["x"]
    ours = simulate(tr, w, physics_rate=200.0, control_rate=200.0).positions
    # both fly the whole horizon (a sample apart at most: RotorPy's last step)
    assert abs(len(theirs) - len(ours)) <= 1
    n = min(len(theirs), len(ours))
    # same controller, same vehicle: the two simulators agree to integrator accuracy
    np.testing.assert_allclose(theirs[:n], ours[:n], atol=1e-4)


def test_rotorpy_default_controller_is_rotorpys_se3control(leg):
    """quadlab's simulator with ``rotorpy_default_controller`` flies like RotorPy's own
    SE3Control (default gains) in RotorPy's simulator: the trackability check of
    ``control.tracking`` stands in for RotorPy's loop (no rotor saturates here)."""
    from quadlab.control.controller import rotorpy_default_controller
    from quadlab.control.rotorpy_adapter import fly_in_rotorpy

    w, tr = leg
    theirs = fly_in_rotorpy(tr, w, sim_rate=200.0, safety_margin=0.0)["state"]["x"]
    ours = simulate(
        tr, w, controller=rotorpy_default_controller(), physics_rate=200.0, control_rate=200.0
    ).positions
    assert abs(len(theirs) - len(ours)) <= 1  # the whole flight, not a prefix
    n = min(len(theirs), len(ours))
    np.testing.assert_allclose(theirs[:n], ours[:n], atol=1e-6)


def test_rotorpy_default_controller_matches_rotorpy_when_rotors_saturate():
    """An aggressive trajectory (the optimised one, which RotorPy's controller cannot fly
    on this leg) saturates rotors; with RotorPy's plain mixer inverse the two loops still
    agree to 1e-6 m while RotorPy's runs (it stops at its first contact)."""
    from quadlab.control.controller import rotorpy_default_controller
    from quadlab.control.rotorpy_adapter import fly_in_rotorpy
    from quadlab.experiments.pipeline import make_trajectory

    w = load_world("lab_maze_3")
    tr = make_trajectory(w, "min-snap", optimize_time=True).trajectory
    kw = {"physics_rate": 500.0, "control_rate": 500.0, "robot_radius": 0.0}
    ours = simulate(tr, w, controller=rotorpy_default_controller(), **kw)
    theirs = fly_in_rotorpy(tr, w, sim_rate=500.0, safety_margin=0.0)["state"]["x"]
    # RotorPy stops where the flight leaves the room (1.23 s in): quadlab's flight is there
    # at the same sample too, so the compared prefix is the whole of RotorPy's flight
    n = len(theirs)
    assert n < len(ours.positions) and n * 0.002 > 1.0
    assert not w.contains(theirs[-1:])[0] and not w.contains(ours.positions[n - 1 : n])[0]
    assert w.contains(theirs[: n - 1]).all() and w.contains(ours.positions[: n - 1]).all()
    assert (ours.commands[:n] >= 2500.0 - 1e-9).any(axis=1).mean() > 0.05  # saturated
    np.testing.assert_allclose(theirs[:n], ours.positions[:n], atol=1e-6)
    # the priority mixer (quadlab's default) would fail that comparison: it flies
    # differently once rotors saturate
    prio = SE3Controller(gains=rotorpy_default_controller().gains, angular_feedforward=False)
    other = simulate(tr, w, controller=prio, **kw).positions
    assert np.abs(other[:n] - theirs[:n]).max() > 1e-5


def test_unknown_allocation_is_refused():
    from quadlab.control import ControlError

    with pytest.raises(ControlError, match="allocation must be one of"):
        SE3Controller(allocation="pseudo-inverse")
