"""``FlightRecord``: one recorded flight, whatever wrote it (a real drone's log or a
simulation), with its phases and the repairs made to it.

Arrays are on the log's own clock ``t`` (N,) s (NanoBench: Unix time of the motion-capture
host; the micro-SD log: seconds since the Crazyflie booted; a simulation: since its start),
SI units, positions in the motion-capture frame. A signal the log lacks is None.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

PHASES = ("ground", "takeoff", "airborne", "landing")
"""The phases a flight is split into (``phases.detect_phases``)."""


@dataclass(frozen=True)
class Phase:
    """One phase of a flight: its name (PHASES) and its first and last time, s (log clock)."""

    name: str
    start: float
    end: float


@dataclass(frozen=True)
class Repair:
    """Rows of a log that were refused and what was done: ``rows`` (first, last) 0-based row
    indices of the file's data (inclusive), ``reason`` why, ``action`` 'trimmed' (the log
    ends before them) or 'dropped' (those rows alone left out)."""

    rows: tuple[int, int]
    reason: str
    action: str

    def as_dict(self) -> dict[str, Any]:
        return {"rows": list(self.rows), "reason": self.reason, "action": self.action}


@dataclass(frozen=True)
class SignalInfo:
    """A signal as the log holds it: its rate (Hz, from the median sample interval) and the
    number of samples it has (its own, before any resampling)."""

    rate_hz: float
    samples: int

    @classmethod
    def of(cls, t: np.ndarray, samples: int | None = None) -> SignalInfo:
        """From a series' sample times t (N,) s: the rate from the median positive
        interval, and its own sample count unless ``samples`` is given."""
        dt = np.diff(np.asarray(t, dtype=float))
        dt = dt[dt > 0]
        rate = float(1.0 / np.median(dt)) if len(dt) else 0.0
        return cls(rate, int(len(t) if samples is None else samples))


@dataclass(frozen=True, eq=False)
class FlightRecord:
    """One recorded flight.

    Attributes:
        source: the file (or a simulation's name). format: 'nanobench-csv',
            'usdlog-v1'/'usdlog-v2' (the firmware's micro-SD log) or 'quadlab-sim'.
        t: (N,) s, ascending.
        position, velocity: (N, 3) m, m/s: the motion-capture truth (None without one).
        quaternion: (N, 4) [x, y, z, w], body to world (truth), or None.
        angular_velocity: (N, 3) rad/s, body rates (truth), or None.
        estimate_position, estimate_velocity: (N, 3) the on-board estimate, or None.
        setpoint_position: (N, 3) m, the position setpoint the controller was given, or None.
        setpoint_velocity: (N, 3) m/s feed-forward where the log holds it, else None.
        duty: (N, 4) the firmware's motor.m1..m4 (0-65535, after battery compensation), or None.
        vbat: (N,) V, battery voltage, or None.
        command_thrust: (N,) the PID's logged collective command (``controller.cmd_thrust``,
            0-65535), or None.
        controller: the on-board controller ('pid', 'mellinger', ...) where known.
        phases: the detected phases (``phases.detect_phases``), in time order.
        signals: name as the log spells it -> SignalInfo.
        repairs: rows refused and what was done (``Repair``).
        null_setpoints: (start, end) s spans in which the log shows the firmware on its
            null setpoint while airborne (motors off; ``null_setpoint.null_setpoints``).
        metadata: what the log's sidecar says (NanoBench's YAML), as read.
    """

    source: str
    format: str
    t: np.ndarray
    position: np.ndarray | None = None
    velocity: np.ndarray | None = None
    quaternion: np.ndarray | None = None
    angular_velocity: np.ndarray | None = None
    estimate_position: np.ndarray | None = None
    estimate_velocity: np.ndarray | None = None
    setpoint_position: np.ndarray | None = None
    setpoint_velocity: np.ndarray | None = None
    duty: np.ndarray | None = None
    vbat: np.ndarray | None = None
    command_thrust: np.ndarray | None = None
    controller: str | None = None
    phases: tuple[Phase, ...] = ()
    signals: dict[str, SignalInfo] = field(default_factory=dict)
    repairs: tuple[Repair, ...] = ()
    null_setpoints: tuple[tuple[float, float], ...] = ()
    metadata: dict[str, Any] = field(default_factory=dict)

    @property
    def duration(self) -> float:
        """s from the first to the last sample."""
        return float(self.t[-1] - self.t[0]) if len(self.t) else 0.0

    @property
    def flown_position(self) -> np.ndarray | None:
        """(N, 3) the best position the log has: the truth, else the on-board estimate."""
        return self.position if self.position is not None else self.estimate_position

    def phase(self, name: str) -> Phase | None:
        """The longest phase called ``name`` (the flight, where a log holds several), or
        None."""
        named = [p for p in self.phases if p.name == name]
        return max(named, key=lambda p: p.end - p.start) if named else None

    def window(self, name: str = "airborne") -> np.ndarray:
        """(N,) bool: the samples inside the phase ``name``."""
        p = self.phase(name)
        if p is None:
            return np.zeros(len(self.t), bool)
        return (self.t >= p.start) & (self.t <= p.end)

    def summary(self) -> dict[str, Any]:
        """What the log holds (``quadlab log --json``): source, format, duration, each signal
        with its rate and samples, the phases with their times, the repairs."""
        return {
            "source": self.source,
            "format": self.format,
            "duration_s": self.duration,
            "controller": self.controller,
            "samples": len(self.t),
            "signals": {
                k: {"rate_hz": v.rate_hz, "samples": v.samples} for k, v in self.signals.items()
            },
            "phases": [{"name": p.name, "start_s": p.start, "end_s": p.end} for p in self.phases],
            "repaired_rows": [r.as_dict() for r in self.repairs],
            "null_setpoints": [{"start_s": a, "end_s": b} for a, b in self.null_setpoints],
            "metadata": self.metadata,
        }
