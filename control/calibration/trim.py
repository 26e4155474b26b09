"""The motor trims a drone flew with (``flightlogs.trim.motor_trim``), as the scenario set
models them (``control.scenarios.trim_scales``): the largest shortfall of a flight's
weakest motor over the calibration's flights.

The trim is the flight's, not the drone's: the NanoBench drone's changes between its
sessions (a propeller or the battery moved), so one value per drone cannot be fitted; the
set flies the worst the flights showed. On the official split's training flights the
weakest motor made 0.86-0.98 of the four's mean (the largest shortfall 14.4 %, B9's
trefoil), the held-out ramp's 0.82. Where a motor sat at full duty (7 of the 35 flights),
the real drone made 0.85-0.94 of four motors at full duty through the curve, and
0.96-1.04 of the weakest's full duty times four: the trim is what caps it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

from quadlab.control.calibration.vehicle_file import VehicleFile
from quadlab.control.flightlogs.record import FlightRecord
from quadlab.control.flightlogs.trim import motor_trim


@dataclass(frozen=True)
class TrimFit:
    """trims: flight file name -> (4,) its motor trim (M1..M4); worst: the largest
    shortfall of a weakest motor, 1 - min(trim), over them (a fraction)."""

    trims: dict[str, tuple[float, float, float, float]]
    worst: float

    def apply(self, vfile: VehicleFile) -> VehicleFile:
        """``vfile`` with ``motor_trim`` (the worst) and each flight's trim in its
        residuals (``motor_trim``: file name -> M1..M4)."""
        res = dict(vfile.residuals)
        res["motor_trim"] = {k: list(v) for k, v in self.trims.items()}
        return replace(vfile, motor_trim=self.worst, residuals=res)


def fit_motor_trim(records: list[FlightRecord], vfile: VehicleFile) -> TrimFit | None:
    """Each flight's trim through ``vfile``'s curve, and the worst; None where no flight
    has a take-off with duty and battery."""
    trims = {}
    for rec in records:
        k = motor_trim(rec, vfile.duty_thrust)
        if k is not None:
            trims[Path(rec.source).name] = tuple(float(x) for x in k)
    if not trims:
        return None
    worst = max(1.0 - min(k) for k in trims.values())
    return TrimFit(trims, float(max(worst, 0.0)))


def with_motor_trim(vfile: VehicleFile, records: list[FlightRecord]) -> VehicleFile:
    """``vfile`` with the worst motor trim of ``records`` (its scenario set then flies it:
    ``VehicleFile.scenario_spreads``); unchanged when none has one."""
    fit = fit_motor_trim(records, vfile)
    return vfile if fit is None else fit.apply(vfile)
