"""Checking start and goal points, and snapping them to grid voxels.

Snapping rule (documented for users): an endpoint p joins the grid at the free voxel whose
centre is nearest to p among those the straight segment from p reaches while keeping the
margin (checked exactly). The first and last segments of a grid path therefore keep the
margin like every other segment. Only voxels within ``SNAP_RADIUS`` voxels are considered.
"""

from __future__ import annotations

import itertools

import numpy as np
from quadlab.maps import OccupancyGrid, World
from quadlab.maps.clearance import segments_clearance
from quadlab.planners.errors import PlanningError

SNAP_RADIUS = 3
"""Voxels searched around an endpoint's own voxel, per axis."""


def check_endpoint(world: World, point: object, margin: float, name: str) -> np.ndarray:
    """Validate a start or goal: shape (3,), finite, inside the bounds, clear by ``margin`` m.

    Returns:
        The point as a (3,) float array.
    """
    p = np.asarray(point, dtype=float) if point is not None else None
    if p is None:
        raise PlanningError(f"{world.name}: no {name} given and the map has none")
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise PlanningError(
            f"{name} must be 3 finite numbers (m), got {np.asarray(point).tolist()}"
        )
    if not world.contains(p):
        raise PlanningError(
            f"{name} {p.tolist()} lies outside the bounds of {world.name} {world.bounds.tolist()}"
        )
    c = float(world.clearance(p))
    if c < margin:
        where = "inside an obstacle" if c < 0 else "within the margin of an obstacle"
        raise PlanningError(
            f"{name} {p.tolist()} lies {where} of {world.name}: clearance {c:.3f} m < margin {margin:g} m"
        )
    return p


_OFFSETS = np.array(list(itertools.product(range(-SNAP_RADIUS, SNAP_RADIUS + 1), repeat=3)))


def snap_to_grid(grid: OccupancyGrid, point: np.ndarray, name: str) -> np.ndarray:
    """The (3,) index of the voxel where ``point`` joins the grid (see the module docstring)."""
    base = grid.metric_to_index(point)
    cand = base + _OFFSETS
    cand = cand[grid.is_free(cand)]
    if len(cand):
        centres = grid.index_to_metric(cand)
        order = np.argsort(np.linalg.norm(centres - point, axis=1), kind="stable")
        cand, centres = cand[order], centres[order]
        for lo in range(0, len(cand), 16):  # nearest first, in small batches
            c = centres[lo : lo + 16]
            clr = segments_clearance(np.broadcast_to(point, c.shape), c, grid.world.obstacles)
            ok = np.nonzero(clr >= grid.margin)[0]
            if len(ok):
                return cand[lo + ok[0]]
    raise PlanningError(
        f"{name} {np.asarray(point).tolist()} cannot join the {grid.resolution.tolist()} m grid of "
        f"{grid.world.name} with margin {grid.margin:g} m: no free voxel within {SNAP_RADIUS} voxels "
        "is reachable in a straight line (use a finer resolution or a smaller margin)"
    )


def hover_clearance(world: World, points: np.ndarray, below: float, above: float) -> np.ndarray:
    """(N,) m: the exact least clearance (``segments_clearance``, which no thin wall slips
    through) of the vertical segments from ``below`` m under to ``above`` m over each of
    ``points`` (N, 3), where a hover there may settle; -inf where a segment leaves the
    bounds."""
    p = np.atleast_2d(np.asarray(points, dtype=float))
    ez = np.array([0.0, 0.0, 1.0])
    lo, hi = p - below * ez, p + above * ez
    c = segments_clearance(lo, hi, world.obstacles)
    return np.where(world.contains(lo) & world.contains(hi), c, -np.inf)


def hover_point(
    world: World,
    goal: np.ndarray,
    clearance: float,
    below: float,
    above: float,
    max_shift: float,
    step: float = 1e-3,
) -> np.ndarray:
    """(3,) the point nearest ``goal`` straight above or below it (within ``max_shift`` m)
    whose hover range (``hover_clearance``) keeps ``clearance`` m from every obstacle inside
    the bounds: ``goal`` itself when it has that room or no such point exists. The shifts
    d = 0, -step, +step, -2 step, ... (m) are tried nearest first."""
    g = np.asarray(goal, dtype=float)
    n = int(np.floor(max(max_shift, 0.0) / step + 1e-9))
    k = np.arange(-n, n + 1)
    d = k[np.argsort(np.abs(k), kind="stable")] * step  # 0, -step, +step, ...
    ez = np.array([0.0, 0.0, 1.0])
    ok = hover_clearance(world, g + d[:, None] * ez, below, above) >= clearance
    if ok[0] or not np.any(ok):
        return g
    return g + d[int(np.argmax(ok))] * ez
