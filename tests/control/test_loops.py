"""The lab's loops (control.loops): names, the offboard link, disturbances and batches in
the firmware loops, and the firmware loop in RotorPy's dynamics agreeing with quadlab's."""

from __future__ import annotations

import numpy as np
import pytest
from quadlab.control import CRAZYFLIE, ControlError, Disturbances, simulate_batch
from quadlab.control.flight_setup import FlightSetup, Link
from quadlab.control.loops import fly
from quadlab.experiments.pipeline import make_trajectory
from quadlab.maps import load_world
from quadlab.trajopt import min_snap


@pytest.fixture(scope="module")
def leg():
    w = load_world("lab_maze_1")
    return w, make_trajectory(w, "min-snap", speed=1.0).trajectory


def _line(speed: float = 0.8):
    return min_snap(np.array([[0.0, 0.0, 1.0], [1.5, 0.5, 1.2], [2.0, -0.5, 1.0]]), speed=speed)


def test_names_parse_and_bad_ones_are_refused():
    assert FlightSetup.parse("report") == FlightSetup("direct", "report")
    assert FlightSetup.parse("lee") == FlightSetup("onboard", "lee")
    s = FlightSetup.parse("offboard:rotorpy", Link(latency=0.02))
    assert (s.loop, s.controller, s.link.latency, s.name) == (
        "offboard",
        "rotorpy",
        0.02,
        "offboard:rotorpy",
    )
    with pytest.raises(ControlError, match="unknown loop 'upside'"):
        FlightSetup("upside")
    with pytest.raises(ControlError, match="controller 'mellinger' cannot fly the direct loop"):
        FlightSetup("direct", "mellinger")
    with pytest.raises(ControlError, match="unknown firmware controller 'x'"):
        FlightSetup("offboard", "report", "x")
    with pytest.raises(ControlError, match=r"link latency must be in \[0, 1\] s, got -0.01"):
        Link(latency=-0.01)
    with pytest.raises(ControlError, match="drop_rate"):
        Link(drop_rate=1.0)
    with pytest.raises(ControlError, match="link rate"):
        Link(rate=0.0)


def test_onboard_needs_pieces_and_direct_takes_no_plant(firmware):
    class Flat:
        duration = 1.0

        def flat_outputs(self, t):
            return _line().flat_outputs(t)

    with pytest.raises(ControlError, match="onboard loop flies a PiecewisePolynomial"):
        fly(Flat(), None, FlightSetup("onboard", "mellinger"))
    with pytest.raises(ControlError, match="direct loop flies quadlab's compiled"):
        fly(_line(), None, FlightSetup(), plant=object())


def test_offboard_at_500_hz_without_latency_flies_like_the_direct_loop(firmware, leg):
    """The same outer loop; only the attitude loop differs (Mellinger's instead of the
    report's): on the 1 m/s lab leg the flown paths stay within 1 cm of each other, where
    each tracks its reference within about 5 cm. 15 ms of latency at 100 Hz moves it more."""
    w, tr = leg
    direct = fly(tr, w, FlightSetup())
    near = fly(tr, w, FlightSetup("offboard", "report", link=Link(rate=500.0, latency=0.0)))
    slow = fly(tr, w, FlightSetup("offboard", "report", link=Link(rate=100.0, latency=0.015)))

    def gap(log):
        pa = np.column_stack([np.interp(log.t, direct.t, direct.positions[:, i]) for i in range(3)])
        return np.linalg.norm(pa - log.positions, axis=1).max()

    assert near.status == slow.status == direct.status == "completed"
    assert gap(near) < 0.01 and direct.tracking_error.max() > 0.03
    assert gap(slow) > gap(near)


def test_latency_and_drops_change_an_offboard_flight_as_they_should(firmware):
    tr = _line(1.2)
    base = fly(tr, None, FlightSetup("offboard", "report"))
    late = fly(tr, None, FlightSetup("offboard", "report", link=Link(latency=0.06)))
    assert late.tracking_error.max() > 1.2 * base.tracking_error.max()
    lossy = fly(tr, None, FlightSetup("offboard", "report", link=Link(drop_rate=0.3, seed=4)))
    sent = int(np.ceil(len(lossy.t) / 10)) - 1  # 100 Hz of a 1 kHz log, the first in place
    dropped = lossy.info["dropped_packets"]
    # binomial(sent, 0.3): within 4 standard deviations
    assert abs(dropped - 0.3 * sent) < 4 * np.sqrt(sent * 0.3 * 0.7)
    assert lossy.status == "completed" and lossy.reached_goal
    assert base.info["dropped_packets"] == 0


def test_disturbances_act_in_the_firmware_loops(firmware):
    tr = _line()
    setup = FlightSetup("onboard", "mellinger")
    calm = fly(tr, None, setup)
    gusty = fly(tr, None, setup, disturbances=Disturbances(gust_std=0.3, seed=1))
    again = fly(tr, None, setup, disturbances=Disturbances(gust_std=0.3, seed=1))
    np.testing.assert_array_equal(gusty.positions, again.positions)  # seeded
    assert gusty.tracking_error.max() > calm.tracking_error.max() + 0.005
    heavy = fly(tr, None, FlightSetup("onboard", "lee"), disturbances=Disturbances(mass_error=0.1))
    light = fly(tr, None, FlightSetup("onboard", "lee"))
    # Lee's integrator is slow: 10 % more mass than it believes pulls it below the line
    assert (heavy.positions[:, 2] - heavy.reference[:, 2]).mean() < (
        light.positions[:, 2] - light.reference[:, 2]
    ).mean() - 0.005
    noisy = fly(tr, None, setup, disturbances=Disturbances(position_noise=0.002, seed=2))
    assert not np.array_equal(noisy.positions, calm.positions)


def test_batch_flies_every_loop_the_same_in_processes(firmware):
    tr = _line()
    jobs = [
        {"trajectory": tr, "setup": FlightSetup.parse(n), "disturbances": Disturbances(seed=i)}
        for i, n in enumerate(("report", "onboard:lee", "offboard:report", "onboard:mellinger"))
    ]
    serial = simulate_batch(jobs)
    parallel = simulate_batch(jobs, processes=2)
    for a, b in zip(serial, parallel, strict=True):
        np.testing.assert_array_equal(a.positions, b.positions)
        assert a.info["loop"] == b.info["loop"]


def test_the_firmware_loop_in_rotorpys_dynamics_agrees_with_quadlabs(firmware):
    """The same firmware code flying RotorPy's Multirotor (scipy's integrator) and quadlab's
    compiled RK4 of the same vehicle: the flown paths agree within 0.1 mm."""
    from quadlab.control.rotorpy_adapter import RotorPyPlant

    tr = _line(1.0)
    setup = FlightSetup("onboard", "mellinger")
    ours = fly(tr, None, setup, settle_time=0.5)
    theirs = fly(tr, None, setup, settle_time=0.5, plant=RotorPyPlant(CRAZYFLIE))
    assert theirs.info["plant"] == "RotorPyPlant" and len(theirs.t) == len(ours.t)
    assert np.linalg.norm(ours.positions - theirs.positions, axis=1).max() < 1e-4
    assert ours.tracking_error.max() > 0.005  # a real flight, not a hover
