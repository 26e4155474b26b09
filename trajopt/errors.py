"""Errors of the trajectory layer (all derive from quadlab's QuadlabError)."""

from __future__ import annotations

from quadlab.maps.errors import NoSolutionError, QuadlabError


class TrajoptError(QuadlabError, ValueError):
    """Bad input to trajectory generation: shapes, durations, orders, limits."""


class SolverError(NoSolutionError):
    """An optimiser did not return a feasible optimum (status given in the message)."""


class ExportError(QuadlabError, ValueError):
    """A trajectory export that cannot be done as asked: a bad file, rate or setting."""


class ExportRefused(ExportError, NoSolutionError):
    """A well-formed trajectory that cannot be exported safely: it does not fit the
    Crazyflie's memory within the fit tolerance, or its pieces break the margin or a
    limit. A property of the trajectory, not bad input (the command line exits 1)."""
