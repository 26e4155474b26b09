"""Where a loop hovers when the vehicle differs from the one its controller believes.

A position loop without an integral (the report's controller and RotorPy's SE3Control, in
the direct loop or offboard) flying a vehicle of mass (1 + dm) m whose rotors give
(1 + dk) times the thrust it commands settles where the commanded thrust carries the true
weight, (1 + dk) m (g - kp_z e) = (1 + dm) m g, so at

    e = g (rho - 1) / kp_z below its setpoint,   rho = (1 + dm) / (1 + dk)

(negative: above). The report's kp_z = 8.95 1/s^2 and 5 % less thrust give 5.8 cm, as
flown (maze_2022_2's goal hover: 0.301 m clearance at the setpoint, 0.243 m flown); the
direct and offboard loops fly these offsets to 1e-4 m (tests/control/test_hover.py). The
firmware's onboard controllers are not modelled (None): Mellinger and PID integrate the
error, so their offset shrinks over seconds (Mellinger: 1.6 cm below after 7 s with 5 %
less thrust), and Lee's ``Kpos_I`` is 0. A certificate flies them all the same.
"""

from __future__ import annotations

from collections.abc import Iterable

from quadlab.control.errors import ControlError
from quadlab.control.flight_setup import GROUND_CONTROLLERS, FlightSetup
from quadlab.control.loops import ground_controller
from quadlab.control.vehicle import GRAVITY


def hover_sag(setup: str, mass_error: float, thrust_error: float) -> float | None:
    """m the loop ``setup`` (a ``FlightSetup`` name) hovers below its setpoint when the true
    vehicle's mass is (1 + mass_error) and its thrust (1 + thrust_error) times the believed
    one's (negative: above; see the module's docstring); None for a loop not modelled."""
    if not (-1.0 < thrust_error and -1.0 < mass_error):
        raise ControlError(
            f"mass_error and thrust_error must be fractions above -1, got {mass_error}, "
            f"{thrust_error}"
        )
    s = FlightSetup.parse(setup)
    if s.loop == "onboard" or s.controller not in GROUND_CONTROLLERS:
        return None
    kp_z = float(ground_controller(s.controller).gains.kp[2])
    rho = (1.0 + mass_error) / (1.0 + thrust_error)
    return GRAVITY * (rho - 1.0) / kp_z


def hover_range(scenarios: Iterable[object]) -> tuple[float, float]:
    """(below, above), m >= 0: the most the scenarios' loops hover below and above the
    setpoint (``hover_sag`` of each ``Scenario``'s setup, mass and thrust errors; the loops
    it does not model count 0)."""
    below = above = 0.0
    for sc in scenarios:
        e = hover_sag(sc.setup, sc.mass_error, sc.thrust_error)  # type: ignore[attr-defined]
        if e is not None:
            below, above = max(below, e), max(above, -e)
    return below, above
