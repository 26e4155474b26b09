"""Errors of the control layer (all derive from quadlab's QuadlabError)."""

from __future__ import annotations

from quadlab.maps.errors import QuadlabError


class ControlError(QuadlabError, ValueError):
    """Bad vehicle parameters, gains, states, references or simulation settings."""


class FlightLogError(ControlError):
    """A flight log that cannot be read or used: a missing column, a bad file, no airborne
    phase (the message names the file and what is missing)."""
