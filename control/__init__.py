"""quadlab.control: the Crazyflie model, the SE(3) geometric controller and the simulator."""

from quadlab.control.batch import simulate_batch
from quadlab.control.controller import ControlCommand, SE3Controller
from quadlab.control.disturbances import Disturbances
from quadlab.control.dynamics import Quadrotor
from quadlab.control.errors import ControlError
from quadlab.control.gains import Gains, report_gains, rotorpy_gains
from quadlab.control.simulator import FlightLog, simulate
from quadlab.control.state import State
from quadlab.control.vehicle import CRAZYFLIE, GRAVITY, VehicleParams, load_vehicle

__all__ = [
    "CRAZYFLIE",
    "GRAVITY",
    "ControlCommand",
    "ControlError",
    "Disturbances",
    "FlightLog",
    "Gains",
    "Quadrotor",
    "SE3Controller",
    "State",
    "VehicleParams",
    "load_vehicle",
    "report_gains",
    "rotorpy_gains",
    "simulate",
    "simulate_batch",
]
