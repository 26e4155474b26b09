"""The hover offset model (control.hover) against flown hovers."""

from __future__ import annotations

import numpy as np
import pytest
from quadlab.control.disturbances import Disturbances
from quadlab.control.errors import ControlError
from quadlab.control.flight_setup import FlightSetup
from quadlab.control.gains import report_gains
from quadlab.control.hover import hover_range, hover_sag
from quadlab.control.loops import fly
from quadlab.control.scenarios import Scenario, ScenarioSpec
from quadlab.control.vehicle import GRAVITY
from quadlab.trajopt.trajectory import PiecewisePolynomial

ERRORS = [(0.0, -0.05), (0.05, 0.0), (0.05, -0.05), (-0.05, 0.05), (0.0, 0.0)]


def _hover_at(z: float) -> PiecewisePolynomial:
    c = np.zeros((1, 8, 4))
    c[0, 0, :3] = [0.0, 0.0, z]
    return PiecewisePolynomial(np.array([0.0, 1.0]), c)


def test_the_report_controller_sags_by_its_position_gain():
    # e = g ((1 + dm) / (1 + dk) - 1) / kp_z: 5 % less thrust, 5.77 cm at kp_z = 8.948
    kp = report_gains().kp[2]
    assert hover_sag("report", 0.0, -0.05) == pytest.approx(
        GRAVITY * (1 / 0.95 - 1) / kp, rel=1e-12
    )
    assert hover_sag("report", 0.0, -0.05) == pytest.approx(0.0577, abs=1e-4)
    assert hover_sag("report", 0.0, 0.0) == 0.0
    assert hover_sag("report", -0.05, 0.05) < 0  # lighter and stronger: it hovers above
    assert hover_sag("onboard:mellinger", 0.0, -0.05) is None  # not modelled
    with pytest.raises(ControlError, match="fractions above -1"):
        hover_sag("report", 0.0, -1.0)
    with pytest.raises(ControlError, match="unknown loop"):
        hover_sag("sideways:report", 0.0, 0.0)


@pytest.mark.parametrize("setup", ["report", "rotorpy"])
@pytest.mark.parametrize(("dm", "dk"), ERRORS)
def test_flown_hovers_settle_where_the_model_says(setup, dm, dk):
    # the direct loop, 6 s after a 1 s hover reference: settled to 0.1 mm of the model
    dist = Disturbances(mass_error=dm, thrust_scale=(1 + dk,) * 4)
    log = fly(_hover_at(1.0), None, FlightSetup.parse(setup), disturbances=dist, settle_time=6.0)
    assert 1.0 - log.positions[-1, 2] == pytest.approx(hover_sag(setup, dm, dk), abs=1e-4)
    np.testing.assert_allclose(log.positions[-1, :2], 0.0, atol=1e-4)


def test_the_offboard_report_loop_hovers_as_the_direct_one():
    pytest.importorskip("cffirmware")
    dist = Disturbances(mass_error=0.05, thrust_scale=(0.95,) * 4)
    log = fly(
        _hover_at(1.0),
        None,
        FlightSetup.parse("offboard:report"),
        disturbances=dist,
        settle_time=6.0,
    )
    assert 1.0 - log.positions[-1, 2] == pytest.approx(hover_sag("report", 0.05, -0.05), abs=1e-4)


def test_the_range_is_over_the_scenarios_it_models():
    spec = ScenarioSpec(setups=("report",), samples=0)
    below, above = hover_range(spec.scenarios())
    # each factor alone at its ends: 5 % less thrust is the lowest (rho = 1/0.95), 5 % less
    # mass the highest (rho = 0.95; 5 % more thrust gives 1/1.05)
    assert below == pytest.approx(hover_sag("report", 0.0, -0.05), rel=1e-12)
    assert above == pytest.approx(-hover_sag("report", -0.05, 0.0), rel=1e-12)
    assert hover_range([Scenario("onboard:lee", mass_error=0.05)]) == (0.0, 0.0)
    assert hover_range([]) == (0.0, 0.0)
