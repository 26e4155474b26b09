"""The solution of a corridor problem."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from quadlab.trajopt.trajectory import PiecewisePolynomial


@dataclass(frozen=True, eq=False)
class CorridorSolution:
    """An optimal trajectory of a ``CorridorProblem`` and how it was found.

    Attributes:
        trajectory: one degree-7 piece per box.
        durations: (S,) piece durations, s.
        budget: (S,) clearance kept from each box's faces, m (the tracking budget e_i).
        jerk_bound, accel_bound: (S,) the bounds J_i, A_i on |jerk| (m/s^3) and
            |acceleration| (m/s^2) on each piece.
        objective: the final value (s). iterations: L-BFGS-B iterations over all penalty weights.
        solve_time: s, building and solving.
        converged: whether L-BFGS-B reported convergence at the last weight; message: what
            it said. An unconverged solution is still checked (feasible) but may be far
            from the optimum.
        dilation: the uniform slow-down (>= 1) that brought an optimiser's result which
            broke a dynamic limit back within it (1: none was needed; the message says
            what it broke).
    """

    trajectory: PiecewisePolynomial
    durations: np.ndarray
    budget: np.ndarray
    jerk_bound: np.ndarray
    accel_bound: np.ndarray
    objective: float
    iterations: int
    solve_time: float
    converged: bool = False
    message: str = ""
    dilation: float = 1.0

    def summary(self) -> dict:
        """JSON-ready figures."""
        return {
            "duration": self.trajectory.duration,
            "pieces": self.trajectory.num_segments,
            "objective": self.objective,
            "iterations": self.iterations,
            "solve_time": self.solve_time,
            "converged": self.converged,
            "message": self.message,
            "dilation": self.dilation,
            "max_budget": float(self.budget.max()),
            "min_budget": float(self.budget.min()),
        }
