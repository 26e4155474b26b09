"""The flightsim / RotorPy trajectory interface: ``update(t)`` returning a dict.

RotorPy and the course's flightsim call ``trajectory.update(t)`` and expect a dict with
keys ``x, x_dot, x_ddot, x_dddot, x_ddddot, yaw, yaw_dot``. This adapter is the one place
quadlab speaks that dict; everywhere else flat outputs are the FlatOutputs dataclass.
"""

from __future__ import annotations

from typing import Any

from quadlab.trajopt.trajectory import FlatOutputs, PiecewisePolynomial


def flat_outputs_to_dict(f: FlatOutputs) -> dict[str, Any]:
    """FlatOutputs as the flightsim / RotorPy dict."""
    return {
        "x": f.x,
        "x_dot": f.x_dot,
        "x_ddot": f.x_ddot,
        "x_dddot": f.x_dddot,
        "x_ddddot": f.x_ddddot,
        "yaw": f.yaw,
        "yaw_dot": f.yaw_dot,
    }


class FlightsimTrajectory:
    """Wrap a PiecewisePolynomial so RotorPy and course code can fly it unchanged."""

    def __init__(self, trajectory: PiecewisePolynomial) -> None:
        self.trajectory = trajectory

    def update(self, t: float) -> dict[str, Any]:
        """Flat outputs at time t (s) as a dict."""
        return flat_outputs_to_dict(self.trajectory.flat_outputs(t))
