"""Spatial-temporal trajectory optimisation through a safe flight corridor (MINCO / GCOPTER
style: Wang et al., T-RO 2022): the waypoints between pieces are free inside the boxes'
overlaps and the piece durations are free; the objective is total time plus a smoothness
weight; every limit and the corridor (shrunk by the tracking budget) hold by the convex-hull
property of Bernstein coefficients, so between samples too.

``problem.CorridorProblem`` states it (checked at construction), ``budget.TrackingBudget``
the clearance a controller's tracking error needs, ``casadi_backend.solve_corridor`` solves
it (MINCO joins and durations, exact casadi gradients, penalties under L-BFGS-B, every
result re-checked exactly), ``solution.CorridorSolution`` holds the result.

Status (issue 14, first part): correct by construction and checked, but not yet fast
(0.3-14 s on the lab's maps) nor wired into ``quadlab trajectory``; see the README.
"""

from quadlab.trajopt.spatiotemporal.budget import TrackingBudget
from quadlab.trajopt.spatiotemporal.casadi_backend import check_solution, solve_corridor
from quadlab.trajopt.spatiotemporal.problem import CorridorProblem
from quadlab.trajopt.spatiotemporal.solution import CorridorSolution

__all__ = [
    "CorridorProblem",
    "CorridorSolution",
    "TrackingBudget",
    "check_solution",
    "solve_corridor",
]
