"""quadlab.planners: grid A* and Dijkstra, OMPL sampling planners, shortcutting.

``plan(world, ...)`` is the entry point; every returned path keeps its margin (checked by
the collision layer).
"""

from quadlab.maps.lazy_exports import lazy_exports

_EXPORTS = {
    "GRID_METHODS": "methods",
    "METHODS": "methods",
    "NoPathError": "errors",
    "OMPL_PLANNERS": "ompl_adapter",
    "PlanResult": "result",
    "PlanningError": "errors",
    "grid_search": "grid",
    "plan": "api",
    "polyline_length": "result",
    "sampling_plan": "sampling",
    "shortcut_path": "shortcut",
}
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
__all__ = sorted(_EXPORTS)
