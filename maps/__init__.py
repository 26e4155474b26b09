"""quadlab.maps: the world model, map files, occupancy grids and the collision layer."""

from quadlab.maps.lazy_exports import lazy_exports

_EXPORTS = {
    "CollisionChecker": "collision",
    "CollisionError": "errors",
    "MapError": "errors",
    "MarginCheck": "collision",
    "NoSolutionError": "errors",
    "OccupancyGrid": "occupancy",
    "QuadlabError": "errors",
    "World": "world",
    "bundled_names": "io",
    "check_path": "collision",
    "check_samples": "collision",
    "load_world": "io",
    "map_problems": "validation",
    "plot_world": "plotting",
    "world_from_dict": "io",
    "world_from_json": "io",
}
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
__all__ = sorted(_EXPORTS)
