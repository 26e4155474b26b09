"""The whole calibration of a vehicle from real flights, in the one order ``quadlab
calibrate`` runs it (``calibrate``): the thrust curve (``thrust``), the estimate error the
scenario set flies (``estimator``), the worst motor trim (``trim``), the motor lag, rotor drag
and rotor height (``body``), optionally the simulation-error refinement (``refine``), then the
tracking scale (``tracking``). Each step is its own module; this one only chains them, so the
command line, the example and the scripts fly the same drone from the same flights.

``refine`` and ``tracking`` replay flights through the firmware's controllers and need its
bindings (``FirmwareMissing``, naming the install, where they are not installed).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

from quadlab.control.calibration.body import BodyFit, fit_body
from quadlab.control.calibration.estimator import with_estimate_error
from quadlab.control.calibration.thrust import (
    NANOBENCH_MASS,
    ThrustFit,
    fit_thrust,
    to_vehicle_file,
)
from quadlab.control.calibration.trim import with_motor_trim
from quadlab.control.calibration.vehicle_file import VehicleFile
from quadlab.control.flightlogs.record import FlightRecord

if TYPE_CHECKING:  # both replay flights through the firmware: imported where run
    from quadlab.control.calibration.refine import ReplayFit
    from quadlab.control.calibration.tracking import TrackingFit


@dataclass(frozen=True)
class Calibration:
    """A vehicle calibrated on some flights: ``vehicle``, the file to write and fly, and
    the fits it came from (None where a step was not run)."""

    vehicle: VehicleFile
    thrust: ThrustFit
    body: BodyFit | None = None
    refined: ReplayFit | None = None
    tracking: TrackingFit | None = None


def calibrate(
    train: Sequence[FlightRecord],
    held_out: Sequence[FlightRecord] = (),
    *,
    mass: float = NANOBENCH_MASS,
    offset: str = "middle",
    freewheel: bool = False,
    body: bool = True,
    refine: bool = False,
    tracking: bool = True,
) -> Calibration:
    """Calibrate a vehicle on ``train``, judged on ``held_out`` (module docstring).

    Args:
        train: the flights to fit on (``flightlogs.read_usable``'s records).
        held_out: flights to judge each fit on, never fitted on.
        mass: kg, the take-off weight (only the thrust over it is identifiable).
        offset, freewheel: the thrust fit's (``thrust.fit_thrust``).
        body: fit the motor lag, rotor drag and rotor height (``body.fit_body``).
        refine: then refine the body by simulation error (``refine.refine``; slow).
        tracking: fit the scenario set's tracking scale (``tracking.fit_tracking_scale``).

    Raises:
        FlightLogError: as ``fit_thrust`` (no flight, a bad mass or offset, a record
            without what the fit needs).
        FirmwareMissing: ``refine`` or ``tracking`` without the firmware bindings.
    """
    train, held_out = list(train), list(held_out)
    fit = fit_thrust(train, mass, freewheel=freewheel, offset=offset)
    veh = with_motor_trim(with_estimate_error(to_vehicle_file(fit, held_out), train), train)
    body_fit = fit_body(train, fit, held_out=held_out) if body else None
    if body_fit is not None:
        veh = body_fit.apply(veh)
    replay_fit = None
    if refine:
        from quadlab.control.calibration.refine import refine as refine_body

        replay_fit = refine_body(veh, train, held_out)
        veh = replay_fit.apply(veh)
    tracking_fit = None
    if tracking:
        from quadlab.control.calibration.tracking import fit_tracking_scale

        tracking_fit = fit_tracking_scale(veh, train, held_out)
        veh = tracking_fit.apply(veh)
    return Calibration(veh, fit, body_fit, replay_fit, tracking_fit)
