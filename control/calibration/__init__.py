"""Calibrating the vehicle from real flights (``control.flightlogs``): the thrust curve
(``thrust``, an equation-error fit), then optionally the rigid body's motor lag, inertia and
rotor drag (``refine``, a simulation-error fit on closed-loop replays), fitted on the
official split's training flights and judged on the others. ``refine`` needs the firmware
bindings and is imported from its module."""

from quadlab.control.calibration.thrust import (
    ThrustFit,
    fit_thrust,
    thrust_residuals,
    to_vehicle_file,
)
from quadlab.control.calibration.vehicle_file import (
    VehicleFile,
    read_vehicle,
    vehicle_from_dict,
    vehicle_params,
)

__all__ = [
    "ThrustFit",
    "VehicleFile",
    "fit_thrust",
    "read_vehicle",
    "thrust_residuals",
    "to_vehicle_file",
    "vehicle_from_dict",
    "vehicle_params",
]
