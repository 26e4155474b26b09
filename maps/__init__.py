"""quadlab.maps: the world model, map files, occupancy grids and the collision layer."""

from quadlab.maps.collision import CollisionChecker, MarginCheck, check_path, check_samples
from quadlab.maps.errors import CollisionError, MapError, NoSolutionError, QuadlabError
from quadlab.maps.io import bundled_names, load_world, world_from_dict, world_from_json
from quadlab.maps.occupancy import OccupancyGrid
from quadlab.maps.plotting import plot_world
from quadlab.maps.validation import map_problems
from quadlab.maps.world import World

__all__ = [
    "CollisionChecker",
    "CollisionError",
    "MapError",
    "MarginCheck",
    "NoSolutionError",
    "OccupancyGrid",
    "QuadlabError",
    "World",
    "bundled_names",
    "check_path",
    "check_samples",
    "load_world",
    "map_problems",
    "plot_world",
    "world_from_dict",
    "world_from_json",
]
