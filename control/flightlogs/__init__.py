"""Recorded flights: one type for any recording (``FlightRecord``), readers for NanoBench's
CSV, the Crazyflie's micro-SD log and quadlab's own simulations, phase detection and the
stated repair of corrupt rows.

Data: NanoBench (Ullah and Baca, "NanoBench: A Multi-Task Benchmark Dataset for
Nano-Quadrotor System Identification, Control, and State Estimation", arXiv 2603.09908,
2026; BSD 3-Clause) and CrazyPAD (Masalimov, Muslimov, Kozlov, Munasypov, "CrazyPAD: A
Dataset for Assessing the Impact of Structural Defects on Nano-Quadcopter Performance",
Data 9(6):79, 2024; MIT), in ``../shared/flight-logs`` with their licences.
"""

from quadlab.control.flightlogs.nanobench import read_nanobench
from quadlab.control.flightlogs.read import read_log, read_usable
from quadlab.control.flightlogs.record import PHASES, FlightRecord, Phase, Repair, SignalInfo
from quadlab.control.flightlogs.simulated import from_flight_log
from quadlab.control.flightlogs.usdlog import decode_usdlog, read_usdlog

__all__ = [
    "PHASES",
    "FlightRecord",
    "Phase",
    "Repair",
    "SignalInfo",
    "decode_usdlog",
    "from_flight_log",
    "read_log",
    "read_nanobench",
    "read_usable",
    "read_usdlog",
]
