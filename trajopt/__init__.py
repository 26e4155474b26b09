"""quadlab.trajopt: trajectories and the QP layer (constant velocity, minimum snap, exports)."""

from quadlab.trajopt.errors import ExportError, ExportRefused, SolverError, TrajoptError
from quadlab.trajopt.flightsim_adapter import FlightsimTrajectory
from quadlab.trajopt.generators import constant_velocity, distance_over_speed, min_snap
from quadlab.trajopt.qp import BACKENDS, LinearConstraints, MinDerivativeProblem, QPSolution, solve
from quadlab.trajopt.trajectory import FlatOutputs, PiecewisePolynomial, Samples

__all__ = [
    "BACKENDS",
    "ExportError",
    "ExportRefused",
    "FlatOutputs",
    "FlightsimTrajectory",
    "LinearConstraints",
    "MinDerivativeProblem",
    "PiecewisePolynomial",
    "QPSolution",
    "Samples",
    "SolverError",
    "TrajoptError",
    "constant_velocity",
    "distance_over_speed",
    "min_snap",
    "solve",
]
