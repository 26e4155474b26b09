"""quadlab.control: the Crazyflie model, the SE(3) geometric controller and the simulator."""

from quadlab.maps.lazy_exports import lazy_exports

_EXPORTS = {
    "CRAZYFLIE": "vehicle",
    "ControlCommand": "controller",
    "ControlError": "errors",
    "Disturbances": "disturbances",
    "FlightLog": "simulator",
    "GRAVITY": "vehicle",
    "Gains": "gains",
    "Quadrotor": "dynamics",
    "SE3Controller": "controller",
    "State": "state",
    "VehicleParams": "vehicle",
    "load_vehicle": "vehicle",
    "report_gains": "gains",
    "rotorpy_gains": "gains",
    "simulate": "simulator",
    "simulate_batch": "batch",
}
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
__all__ = sorted(_EXPORTS)
