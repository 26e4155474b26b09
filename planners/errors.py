"""Errors of the planners (all derive from quadlab's QuadlabError)."""

from __future__ import annotations

from quadlab.maps.errors import NoSolutionError, QuadlabError


class PlanningError(QuadlabError, ValueError):
    """A planning request that is malformed (bad endpoint, resolution, margin or method)."""


class NoPathError(NoSolutionError):
    """A well-formed request without a solution: the goal is unreachable, or time ran out.

    Attributes:
        reason: ``"unreachable"`` or ``"timeout"`` (or ``"unverified"`` when a planner's
            path failed the final margin check).
    """

    def __init__(self, message: str, reason: str = "unreachable") -> None:
        self.reason = reason
        super().__init__(message)
