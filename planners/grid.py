"""A* and Dijkstra on the occupancy grid: one search core, two settings.

The graph is 26-connected with metric edge lengths; A* uses the octile distance (admissible
and consistent), Dijkstra none, so both return the same optimal cost and A* expands fewer
nodes. Defaults are the lab report's: 0.11 m voxels and a 0.25 m margin.
"""

from __future__ import annotations

import time

import numpy as np
from quadlab.maps import MapError, OccupancyGrid, World
from quadlab.planners._search_kernel import best_first_search
from quadlab.planners.altitude import height_above_support
from quadlab.planners.endpoints import check_endpoint, snap_to_grid
from quadlab.planners.errors import NoPathError, PlanningError
from quadlab.planners.methods import GRID_METHODS
from quadlab.planners.result import PlanResult, polyline_length, verified_path
from quadlab.planners.wide_berth import clearance_deficit

_NO_COST = np.zeros((1, 1, 1))


def grid_search(
    world: World,
    start: np.ndarray | None = None,
    goal: np.ndarray | None = None,
    *,
    method: str = "astar",
    resolution: float | np.ndarray = 0.11,
    margin: float = 0.25,
    altitude_weight: float = 0.0,
    clearance_weight: float = 0.0,
    preferred_clearance: float = 0.6,
    grid: OccupancyGrid | None = None,
) -> PlanResult:
    """Shortest grid path from start to goal keeping ``margin`` from every obstacle.

    Args:
        world: the World.
        start, goal: (3,) positions in m (default: the map's).
        method: ``"astar"`` or ``"dijkstra"``.
        resolution: voxel size, m (scalar or (3,)).
        margin: obstacle clearance, m.
        altitude_weight: weight (1/m) of the low-altitude cost; 0 plans shortest paths.
        clearance_weight: weight (1/m) of the wide-berth cost (``wide_berth``): per metre
            flown, ``clearance_weight`` x how far the clearance falls short of
            ``preferred_clearance`` (m); 0 plans shortest paths.
        grid: a prebuilt OccupancyGrid of ``world`` at this resolution and margin.

    Returns:
        A PlanResult whose path starts exactly at ``start`` and ends exactly at ``goal``.

    Raises:
        PlanningError: bad method, resolution, margin or endpoint.
        NoPathError: the goal is unreachable with this margin.
    """
    t0 = time.perf_counter()
    if method not in GRID_METHODS:
        raise PlanningError(f"unknown grid method {method!r} (expected one of {GRID_METHODS})")
    for name, value in (
        ("altitude_weight", altitude_weight),
        ("clearance_weight", clearance_weight),
        ("preferred_clearance", preferred_clearance),
    ):
        if not (np.isfinite(value) and value >= 0):
            raise PlanningError(f"{name} must be a finite number >= 0, got {value}")
    _check_margin(margin)
    s = check_endpoint(world, world.start if start is None else start, margin, "start")
    g = check_endpoint(world, world.goal if goal is None else goal, margin, "goal")
    if grid is None:
        try:
            grid = OccupancyGrid.build(world, resolution, margin)
        except MapError as exc:  # resolution out of range: a bad planning request
            raise PlanningError(str(exc)) from None
    si = snap_to_grid(grid, s, "start")
    gi = snap_to_grid(grid, g, "goal")
    cost_field = _NO_COST
    if altitude_weight > 0:
        cost_field = altitude_weight * height_above_support(grid)
    if clearance_weight > 0 and preferred_clearance > 0:
        cost_field = cost_field + clearance_weight * clearance_deficit(grid, preferred_clearance)
    idx, cost, expanded = best_first_search(
        grid.occupied,
        grid.resolution,
        si,
        gi,
        1.0 if method == "astar" else 0.0,
        cost_field,
        1.0 if cost_field.shape == grid.shape else 0.0,
    )
    if len(idx) == 0:
        raise NoPathError(
            f"no path from {s.tolist()} to {g.tolist()} in {world.name} with margin {margin:g} m "
            f"at {grid.resolution.tolist()} m resolution ({expanded} voxels explored)"
        )
    path = np.vstack([s, grid.index_to_metric(idx), g])
    keep = np.ones(len(path), dtype=bool)
    keep[1:] = np.linalg.norm(np.diff(path, axis=0), axis=1) > 1e-12
    path = path[keep]
    verdict = verified_path(world, path, margin, f"{method} path")
    snap = (
        float(np.linalg.norm(path[1] - s) + np.linalg.norm(path[-1] - path[-2]))
        if len(path) > 2
        else 0.0
    )
    return PlanResult(
        path=path,
        length=polyline_length(path),
        method=method,
        margin=float(margin),
        min_clearance=verdict.min_clearance,
        planning_time=time.perf_counter() - t0,
        expanded=int(expanded),
        cost=float(cost) + snap,
        resolution=grid.resolution,
        info={
            "start_voxel": si.tolist(),
            "goal_voxel": gi.tolist(),
            "grid_shape": list(grid.shape),
        },
    )


def _check_margin(margin: float) -> None:
    if not (np.isfinite(margin) and margin >= 0):
        raise PlanningError(f"margin must be a finite number >= 0 m, got {margin}")
