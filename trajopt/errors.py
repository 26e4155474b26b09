"""Errors of the trajectory layer (all derive from quadlab's QuadlabError)."""

from __future__ import annotations

from quadlab.maps.errors import QuadlabError


class TrajoptError(QuadlabError, ValueError):
    """Bad input to trajectory generation: shapes, durations, orders, limits."""


class SolverError(QuadlabError):
    """A QP backend did not return an optimal solution (status given in the message)."""


class ExportError(QuadlabError, ValueError):
    """A trajectory that cannot be written in the requested format (e.g. too many pieces)."""
