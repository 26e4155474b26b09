"""quadlab.planners: grid A* and Dijkstra, OMPL sampling planners, shortcutting.

``plan(world, ...)`` is the entry point; every returned path keeps its margin (checked by
the collision layer).
"""

from quadlab.planners.api import METHODS, plan
from quadlab.planners.errors import NoPathError, PlanningError
from quadlab.planners.grid_search import GRID_METHODS, grid_search
from quadlab.planners.ompl_adapter import OMPL_PLANNERS
from quadlab.planners.result import PlanResult, polyline_length
from quadlab.planners.sampling import sampling_plan
from quadlab.planners.shortcut import shortcut_path

__all__ = [
    "GRID_METHODS",
    "METHODS",
    "OMPL_PLANNERS",
    "NoPathError",
    "PlanResult",
    "PlanningError",
    "grid_search",
    "plan",
    "polyline_length",
    "sampling_plan",
    "shortcut_path",
]
