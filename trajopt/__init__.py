"""quadlab.trajopt: trajectories and the QP layer (constant velocity, minimum snap, exports)."""

from quadlab.maps.lazy_exports import lazy_exports

_EXPORTS = {
    "BACKENDS": "qp",
    "ExportError": "errors",
    "ExportRefused": "errors",
    "FlatOutputs": "trajectory",
    "FlightsimTrajectory": "flightsim_adapter",
    "LinearConstraints": "qp",
    "MinDerivativeProblem": "qp",
    "PiecewisePolynomial": "trajectory",
    "QPSolution": "qp",
    "Samples": "trajectory",
    "SolverError": "errors",
    "TrajoptError": "errors",
    "constant_velocity": "generators",
    "distance_over_speed": "generators",
    "min_snap": "generators",
    "solve": "qp",
}
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
__all__ = sorted(_EXPORTS)
