"""The QP layer: one minimum-derivative problem, several backends, one solution type.

``problem.py`` states the problem, ``solution.py`` holds the answer, ``exceptions`` live in
``quadlab.trajopt.errors``; each backend is a module of its own (``closed_form``,
``osqp_backend``, ``cvxpy_backend``) and ``solve`` picks one.
"""

from quadlab.trajopt.qp.problem import LinearConstraints, MinDerivativeProblem
from quadlab.trajopt.qp.solution import QPSolution
from quadlab.trajopt.qp.solve import BACKENDS, solve

__all__ = ["BACKENDS", "LinearConstraints", "MinDerivativeProblem", "QPSolution", "solve"]
