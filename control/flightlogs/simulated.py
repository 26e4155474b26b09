"""quadlab's own simulated flights as FlightRecords, so a simulation and a real flight are
compared by the same code."""

from __future__ import annotations

import numpy as np
from quadlab.control.flightlogs.phases import detect_phases
from quadlab.control.flightlogs.record import FlightRecord, SignalInfo
from quadlab.control.simulator import FlightLog


def from_flight_log(log: FlightLog, name: str = "simulation") -> FlightRecord:
    """A simulated flight (``simulator.FlightLog``) as a FlightRecord: the simulated state is
    its truth and its estimate, the reference its setpoint (position and velocity). Its
    phases come from its height; a flight that never lifts 0.25 m off its start is all
    'airborne' (it starts in the air, as quadlab's flights do)."""
    from quadlab.control.errors import FlightLogError
    from quadlab.control.flightlogs.record import Phase

    t = np.asarray(log.t, dtype=float)
    s = log.states
    try:
        phases = detect_phases(t, s[:, 2], name)
    except FlightLogError:
        phases = (Phase("airborne", float(t[0]), float(t[-1])),)
    signals = {
        k: SignalInfo.of(t) for k in ("x", "y", "z", "vx", "vy", "vz", "qx", "qy", "qz", "qw")
    }
    return FlightRecord(
        source=name,
        format="quadlab-sim",
        t=t,
        position=s[:, 0:3].copy(),
        velocity=s[:, 3:6].copy(),
        quaternion=s[:, 6:10].copy(),
        estimate_position=s[:, 0:3].copy(),
        estimate_velocity=s[:, 3:6].copy(),
        setpoint_position=log.reference[:, 0:3].copy(),
        setpoint_velocity=log.reference[:, 3:6].copy(),
        controller=log.info.get("controller"),
        phases=phases,
        signals=signals,
        metadata={"status": log.status, "loop": log.info.get("loop")},
    )
