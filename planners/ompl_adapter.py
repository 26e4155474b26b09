"""Every quirk of the ``ompl`` pip package (2.x, nanobind bindings) in one place.

* The validity checker must return a Python ``bool``: a numpy bool raises std::bad_cast
  inside ``solve``.
* The random seed can be set once per process, before any OMPL object draws a number;
  later calls to ``RNG.setSeed`` only print an error. Seeded plans therefore run in a fresh
  spawned process that sets the seed first (unseeded plans run in this process).
* The motion-check resolution is a *fraction of the space's maximum extent*; we set it from
  a step in metres, and states are tested at ``margin + step / 2`` so no point of a motion
  comes closer than the margin (the default, 1 % of the extent, about 15 cm in a 10 x 10 x
  3 m map, let paths pass 8 mm inside the margin).
* ``PathGeometric.clearance()`` looks only at vertices: never used, paths are re-checked by
  the collision layer instead.
* LazyPRM*, ABIT*, AIT* and EIT* are not in this build; FMT* is ``og.FMT``.
* Objects must be released before interpreter exit (we keep them local and collect), or
  nanobind prints reference-leak warnings.
"""

from __future__ import annotations

import gc
import time
from dataclasses import dataclass

import numpy as np

OMPL_PLANNERS = {
    "rrtconnect": "RRTConnect",
    "rrtstar": "RRTstar",
    "informedrrtstar": "InformedRRTstar",
    "bitstar": "BITstar",
    "prmstar": "PRMstar",
    "aorrtc": "AORRTC",
    "fmtstar": "FMT",
}
"""quadlab's method names and the ompl.geometric classes behind them."""


@dataclass(frozen=True)
class OmplQuery:
    """Everything a planning run needs, picklable for a spawned process (SI units)."""

    planner: str
    bounds: np.ndarray  # (6,)
    boxes: np.ndarray  # (K, 6)
    start: np.ndarray  # (3,)
    goal: np.ndarray  # (3,)
    margin: float
    step: float  # motion-check step, m
    time_limit: float  # s
    simplify: bool
    seed: int | None
    max_checks: int | None = None  # state validity checks after which planning stops


@dataclass(frozen=True)
class OmplOutcome:
    """What OMPL returned: status text, path (N, 3) or None, solve time (s)."""

    status: str
    path: np.ndarray | None
    solve_time: float
    exact: bool
    checks: int = 0


def solve(q: OmplQuery) -> OmplOutcome:
    """Run one OMPL query in this process (the seed, if any, must not have been used yet)."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou
    from quadlab.maps._clearance_kernel import point_clearance

    ou.setLogLevel(ou.LOG_NONE)
    if q.seed is not None:
        ou.RNG.setSeed(int(q.seed))
    space = ob.RealVectorStateSpace(3)
    bounds = ob.RealVectorBounds(3)
    for i in range(3):
        bounds.setLow(i, float(q.bounds[2 * i]))
        bounds.setHigh(i, float(q.bounds[2 * i + 1]))
    space.setBounds(bounds)
    setup = og.SimpleSetup(space)
    boxes = np.ascontiguousarray(q.boxes, dtype=float).reshape(-1, 6)
    need = q.margin + q.step / 2.0
    point_clearance(0.0, 0.0, 0.0, boxes)  # load the compiled kernel outside the time limit

    checks = [0]

    def valid(state) -> bool:
        checks[0] += 1
        return bool(point_clearance(state[0], state[1], state[2], boxes) >= need)

    setup.setStateValidityChecker(valid)
    si = setup.getSpaceInformation()
    si.setStateValidityCheckingResolution(q.step / space.getMaximumExtent())
    start, goal = space.allocState(), space.allocState()
    for i in range(3):
        start[i] = float(q.start[i])
        goal[i] = float(q.goal[i])
    setup.setStartAndGoalStates(start, goal)
    setup.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
    setup.setPlanner(getattr(og, OMPL_PLANNERS[q.planner])(si))
    t0 = time.perf_counter()
    if q.max_checks is None:
        status = setup.solve(float(q.time_limit))
    else:  # a budget of work, not of wall time: the same plan on a busy machine
        budget = int(q.max_checks)
        ptc = ob.plannerOrTerminationCondition(
            ob.timedPlannerTerminationCondition(float(q.time_limit)),
            ob.PlannerTerminationCondition(lambda: checks[0] >= budget),
        )
        status = setup.solve(ptc)
    elapsed = time.perf_counter() - t0
    exact = bool(setup.haveExactSolutionPath())
    path = None
    if exact:
        if q.simplify:
            setup.simplifySolution()
        geo = setup.getSolutionPath()
        path = np.array(
            [
                [geo.getState(i)[0], geo.getState(i)[1], geo.getState(i)[2]]
                for i in range(geo.getStateCount())
            ]
        )
        del geo
    text = str(status)
    del setup, si, space, bounds, start, goal, status
    gc.collect()
    return OmplOutcome(text, path, elapsed, exact, checks[0])


def solve_isolated(q: OmplQuery) -> OmplOutcome:
    """Run one query in a fresh spawned process, so its seed governs all sampling."""
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    with ctx.Pool(1) as pool:
        return pool.apply(solve, (q,))
