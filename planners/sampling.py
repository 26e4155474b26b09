"""OMPL sampling planners in R^3 within the map's bounds (see ompl_adapter for the quirks)."""

from __future__ import annotations

import time

import numpy as np
from quadlab.maps import World
from quadlab.planners.endpoints import check_endpoint
from quadlab.planners.errors import NoPathError, PlanningError
from quadlab.planners.ompl_adapter import OMPL_PLANNERS, OmplQuery, solve, solve_isolated
from quadlab.planners.result import PlanResult, polyline_length, verified_path

THREADED = ("prmstar",)
"""Planners that sample in a thread of their own (OMPL's PRM family): a work budget cannot
make them reproducible, and OMPL's Python termination condition deadlocks with it."""


def sampling_plan(
    world: World,
    start: np.ndarray | None = None,
    goal: np.ndarray | None = None,
    *,
    method: str = "rrtconnect",
    margin: float = 0.25,
    time_limit: float = 1.0,
    seed: int | None = None,
    simplify: bool = True,
    step: float = 0.02,
    max_checks: int | None = None,
) -> PlanResult:
    """Plan with an OMPL planner; every returned path is re-checked by the collision layer.

    Args:
        world: the World.
        start, goal: (3,) positions in m (default: the map's).
        method: one of ``OMPL_PLANNERS`` (rrtconnect, rrtstar, informedrrtstar, bitstar,
            prmstar, aorrtc, fmtstar).
        margin: obstacle clearance, m.
        time_limit: planning time, s. Anytime planners (RRT*, BIT*, ...) use all of it,
            so what they return depends on how busy the machine is; ``max_checks`` does not.
        seed: random seed; a seeded query runs in a fresh process so that the seed governs
            all sampling (reproducible for planners that stop at their first solution).
        simplify: apply OMPL's path simplification (motion-checked like the planner).
        step: motion-check step, m; states are tested at ``margin + step / 2``.
        max_checks: stop after this many state validity checks (a budget of work), or at
            ``time_limit``, whichever comes first; None: the time limit alone. With a seed,
            a work budget gives the same plan however loaded the machine is.

    Raises:
        PlanningError: unknown method, bad limits or endpoints.
        NoPathError: no exact solution in the time limit (``reason="timeout"``).
    """
    t0 = time.perf_counter()
    if method not in OMPL_PLANNERS:
        raise PlanningError(
            f"unknown OMPL method {method!r} (expected one of {tuple(OMPL_PLANNERS)})"
        )
    if not (np.isfinite(time_limit) and 0 < time_limit <= 3600):
        raise PlanningError(f"time_limit must be in (0, 3600] s, got {time_limit}")
    if max_checks is not None and not (
        isinstance(max_checks, (int, np.integer))
        and not isinstance(max_checks, bool)
        and max_checks >= 1
    ):
        raise PlanningError(f"max_checks must be an integer >= 1 or None, got {max_checks!r}")
    if max_checks is not None and method in THREADED:
        raise PlanningError(
            f"max_checks: {method} grows its roadmap in a second thread, so its work is not "
            "reproducible; give it time_limit alone"
        )
    if not (np.isfinite(step) and 1e-4 <= step <= 1.0):
        raise PlanningError(f"step must be in [1e-4, 1] m, got {step}")
    if not (np.isfinite(margin) and margin >= 0):
        raise PlanningError(f"margin must be a finite number >= 0 m, got {margin}")
    s = check_endpoint(world, world.start if start is None else start, margin + step / 2, "start")
    g = check_endpoint(world, world.goal if goal is None else goal, margin + step / 2, "goal")
    q = OmplQuery(
        method,
        world.bounds,
        world.obstacles,
        s,
        g,
        float(margin),
        float(step),
        float(time_limit),
        bool(simplify),
        seed,
        None if max_checks is None else int(max_checks),
    )
    out = solve(q) if seed is None else solve_isolated(q)
    if out.path is None:
        raise NoPathError(
            f"{method} found no path from {s.tolist()} to {g.tolist()} in {world.name} within "
            f"the time limit of {time_limit:g} s"
            + ("" if max_checks is None else f" or {max_checks} validity checks")
            + f" (margin {margin:g} m): {out.status}",
            reason="timeout",
        )
    path = out.path
    path[0], path[-1] = s, g
    verdict = verified_path(world, path, margin, f"{method} path")
    return PlanResult(
        path=path,
        length=polyline_length(path),
        method=method,
        margin=float(margin),
        min_clearance=verdict.min_clearance,
        planning_time=time.perf_counter() - t0,
        cost=polyline_length(path),
        info={
            "solve_time": out.solve_time,
            "status": out.status,
            "seed": seed,
            "step": step,
            "checks": out.checks,
        },
    )
