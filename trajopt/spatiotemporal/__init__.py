"""Spatial-temporal trajectory optimisation through a safe flight corridor (MINCO / GCOPTER
style: Wang et al., T-RO 2022): the waypoints between pieces are free inside the boxes'
overlaps and the piece durations are free; the objective is total time plus a smoothness
weight; every limit and the corridor (shrunk by the tracking budget) hold by the convex-hull
property of Bernstein coefficients, so between samples too.

``problem.CorridorProblem`` states it (checked at construction), ``budget.TrackingBudget``
the clearance a controller's tracking error needs, ``minco.MincoSystem`` the pieces through
given joins and durations and its adjoint, ``lbfgs_backend.solve_corridor`` solves it
(exact gradients from a compiled kernel, penalties under L-BFGS-B, every result
re-checked exactly),
``solution.CorridorSolution`` holds the result.

``point_mass.PointMassProblem`` and ``ipopt_backend.solve_point_mass`` give the physical
limit through the same corridor (a point mass under the thrust ball, IPOPT).

Status (issue 14): correct by construction and checked, 0.1-0.5 s on the lab's legs and
1-3 s on maps of 14-22 pieces (``bench_flight_ready``); used by ``experiments.flight_ready``
and so by ``quadlab trajectory --optimize-time``.
"""

from quadlab.trajopt.spatiotemporal.budget import TrackingBudget
from quadlab.trajopt.spatiotemporal.lbfgs_backend import check_solution, solve_corridor
from quadlab.trajopt.spatiotemporal.problem import CorridorProblem
from quadlab.trajopt.spatiotemporal.solution import CorridorSolution

__all__ = [
    "CorridorProblem",
    "CorridorSolution",
    "TrackingBudget",
    "check_solution",
    "solve_corridor",
]
