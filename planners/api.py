"""``plan``: the one entry point to every planner."""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
from quadlab.maps import World
from quadlab.planners.errors import PlanningError
from quadlab.planners.grid import grid_search
from quadlab.planners.methods import GRID_METHODS, METHODS
from quadlab.planners.ompl_adapter import OMPL_PLANNERS
from quadlab.planners.result import PlanResult, polyline_length, verified_path
from quadlab.planners.sampling import sampling_plan
from quadlab.planners.shortcut import shortcut_path

"""Every method name ``plan`` accepts."""


def plan(
    world: World,
    start: np.ndarray | None = None,
    goal: np.ndarray | None = None,
    method: str = "astar",
    resolution: float | np.ndarray = 0.11,
    margin: float = 0.25,
    time_limit: float = 1.0,
    seed: int | None = None,
    shortcut: bool = False,
    *,
    simplify: bool = True,
    altitude_weight: float = 0.0,
    clearance_weight: float = 0.0,
    preferred_clearance: float = 0.6,
    step: float = 0.02,
    max_checks: int | None = None,
) -> PlanResult:
    """Plan a path that keeps ``margin`` (m) from every obstacle.

    Defaults are the lab report's: A* on a 0.11 m grid with a 0.25 m margin, and the dense
    path as it is (``shortcut=False``).

    Args:
        world: the World.
        start, goal: (3,) positions in m (default: the map's).
        method: ``"astar"``, ``"dijkstra"`` or an OMPL planner (see ``METHODS``).
        resolution: grid voxel size for the grid methods, m.
        margin: obstacle clearance, m.
        time_limit: OMPL planning time, s.
        seed: OMPL random seed.
        shortcut: prune the path to line-of-sight waypoints.
        simplify: OMPL path simplification.
        altitude_weight: the grid methods' low-altitude cost weight, 1/m.
        clearance_weight: the grid methods' wide-berth cost weight, 1/m: paths keep
            ``preferred_clearance`` (m) where the map has room, and the shortcut keeps that
            berth (``planners.wide_berth``).
        step: OMPL motion-check step, m.
        max_checks: OMPL only: stop after this many state validity checks (or at the time
            limit, whichever comes first); with a seed, the plan is then the same on a busy
            machine as on a quiet one.

    Returns:
        A PlanResult (path (N, 3), length, expanded, planning time, method, margin).

    Raises:
        PlanningError: bad input (naming the value); NoPathError: no path exists / time ran out.
    """
    t0 = time.perf_counter()
    if method in GRID_METHODS:
        res = grid_search(
            world,
            start,
            goal,
            method=method,
            resolution=resolution,
            margin=margin,
            altitude_weight=altitude_weight,
            clearance_weight=clearance_weight,
            preferred_clearance=preferred_clearance,
        )
    elif method in OMPL_PLANNERS:
        if altitude_weight or clearance_weight:
            raise PlanningError(
                f"altitude_weight and clearance_weight apply to the grid methods "
                f"{GRID_METHODS}, not to {method!r}"
            )
        res = sampling_plan(
            world,
            start,
            goal,
            method=method,
            margin=margin,
            time_limit=time_limit,
            seed=seed,
            simplify=simplify,
            step=step,
            max_checks=max_checks,
        )
    else:
        raise PlanningError(
            f"unknown planning method {method!r} (expected one of {', '.join(METHODS)})"
        )
    if shortcut:
        berth = preferred_clearance if clearance_weight > 0 else None
        path = shortcut_path(world, res.path, margin, berth)
        verdict = verified_path(world, path, margin, "the shortcut path")
        res = replace(
            res,
            path=path,
            length=polyline_length(path),
            min_clearance=verdict.min_clearance,
            info={**res.info, "dense_length": res.length, "dense_vertices": len(res.path)},
        )
    return replace(res, planning_time=time.perf_counter() - t0)
