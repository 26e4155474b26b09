"""Tracking budgets of the controllers: how much clearance each loop's flights lose against
their reference (``trajopt.spatiotemporal.budget.TrackingBudget``), calibrated on the
scenario set.

``CALIBRATED`` holds, per ``loop:controller`` name, the budget fitted by
``experiments.calibrate_budget`` (its docstring states the data and the fit).
``budget_for(setups)`` takes each field's largest value over the named setups: the sum of
maxima bounds every setup's prediction from above.
"""

from __future__ import annotations

from quadlab.control.errors import ControlError
from quadlab.control.flight_setup import FlightSetup
from quadlab.trajopt.spatiotemporal.budget import TrackingBudget

CALIBRATED: dict[str, TrackingBudget] = {
    "direct:report": TrackingBudget(0.0, 0.0, 4.512e-3),
    "direct:rotorpy": TrackingBudget(0.0, 0.0, 5.025e-2),
    "onboard:mellinger": TrackingBudget(0.0, 0.0, 0.0),
    "onboard:lee": TrackingBudget(0.0066, 0.0, 2.765e-3),
    "offboard:report": TrackingBudget(0.0, 0.0, 1.934e-3),
}
"""Per setup (canonical ``loop:controller``): floor (m), jerk_gain (s^3), accel_gain (s^2),
from ``python3 -m quadlab.experiments.scripts.calibrate_budget`` (123 pieces: five bundled maps at
three thrust levels, every setup's scenarios of the default set; 0-15 pieces fell short
per setup, the rest kept the margin with no budget)."""
DEFAULT = TrackingBudget(
    max(b.floor for b in CALIBRATED.values()),
    max(b.jerk_gain for b in CALIBRATED.values()),
    max(b.accel_gain for b in CALIBRATED.values()),
)
"""For a setup without its own calibration: every field's largest calibrated value."""


def budget_for(setups: tuple[str, ...]) -> TrackingBudget:
    """The budget covering every named setup (``loop:controller`` or a direct-loop
    controller name): each field's largest calibrated value."""
    if not setups:
        raise ControlError("budget_for: expected at least one flight setup")
    found = []
    for name in setups:
        s = FlightSetup.parse(name)
        found.append(CALIBRATED.get(f"{s.loop}:{s.controller}", DEFAULT))
    return TrackingBudget(
        max(b.floor for b in found),
        max(b.jerk_gain for b in found),
        max(b.accel_gain for b in found),
    )
