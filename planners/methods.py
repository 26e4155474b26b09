"""The planners' names: the grid searches and OMPL's (``ompl_adapter.OMPL_PLANNERS``).
Light on purpose: the command line builds its options from them before it plans."""

from __future__ import annotations

from quadlab.planners.ompl_adapter import OMPL_PLANNERS

GRID_METHODS = ("astar", "dijkstra")
"""The grid searches (``planners.grid``)."""
METHODS = (*GRID_METHODS, *OMPL_PLANNERS)
"""Every planner ``plan`` takes."""
