"""Errors of the control layer (all derive from quadlab's QuadlabError)."""

from __future__ import annotations

from quadlab.maps.errors import QuadlabError


class ControlError(QuadlabError, ValueError):
    """Bad vehicle parameters, gains, states, references or simulation settings."""
