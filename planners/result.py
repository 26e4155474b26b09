"""The result of a planning query."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass(frozen=True, eq=False)
class PlanResult:
    """A collision-free path and how it was found.

    Attributes:
        path: (N, 3) vertices in m; the first is exactly the start, the last exactly the goal.
        length: length of that polyline, m.
        method: planner name, e.g. ``"astar"``.
        margin: obstacle clearance the path keeps (checked exactly), m.
        min_clearance: exact minimum clearance of the path, m (>= margin).
        planning_time: wall time of the query, s (grid building included).
        expanded: nodes expanded by a graph search, or None for sampling planners.
        cost: the search's objective (length plus any altitude term), m.
        resolution: (3,) grid resolution for grid planners, else None, m.
        info: further method-specific figures.
    """

    path: np.ndarray
    length: float
    method: str
    margin: float
    min_clearance: float
    planning_time: float
    expanded: int | None = None
    cost: float | None = None
    resolution: np.ndarray | None = None
    info: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (keys method, path, length, expanded, planning_time, margin, ...)."""
        return {
            "method": self.method,
            "path": self.path.tolist(),
            "length": self.length,
            "expanded": self.expanded,
            "planning_time": self.planning_time,
            "margin": self.margin,
            "min_clearance": self.min_clearance,
            "cost": self.cost,
        }


def polyline_length(path: np.ndarray) -> float:
    """Length (m) of the polyline through the (N, 3) vertices."""
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum()) if len(path) > 1 else 0.0


def verified_path(world, path: np.ndarray, margin: float, what: str):
    """The collision layer's MarginCheck of ``path``; raises NoPathError ("unverified")
    rather than let a path that fails it out of the planners."""
    from quadlab.maps import check_path
    from quadlab.planners.errors import NoPathError

    verdict = check_path(world, path, margin)
    if not verdict.ok:
        raise NoPathError(
            f"{what} failed the margin check at segment {verdict.first_violation} "
            f"(clearance {verdict.min_clearance:.4f} m < {margin:g} m)",
            reason="unverified",
        )
    return verdict
