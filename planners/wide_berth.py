"""The wide-berth cost: keep away from obstacles where the map has room.

A fast flight's tracking error eats into the clearance, most in turns. The graph search
adds ``weight * deficit`` per metre flown, where a voxel's deficit is how far (m) its
centre's clearance falls short of the preferred clearance, so the edge cost becomes
``length * (1 + weight * mean deficit of its two voxels)`` (weight in 1/m): the path
takes the middle of gaps narrower than twice the preferred clearance and passes wider
obstacles at the preferred clearance, at a small cost in length.
"""

from __future__ import annotations

import numpy as np
from quadlab.maps import OccupancyGrid


def clearance_deficit(grid: OccupancyGrid, preferred: float) -> np.ndarray:
    """(nx, ny, nz) ``max(0, preferred - clearance)`` (m) of each voxel centre (exact
    distance to the nearest box; 0 where the map has no obstacles)."""
    w = grid.world
    axes = [w.lower[a] + grid.resolution[a] * (np.arange(grid.shape[a]) + 0.5) for a in range(3)]
    if len(w.obstacles) == 0:
        return np.zeros(grid.shape)
    centres = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    clr = np.asarray(w.clearance(centres), dtype=float).reshape(grid.shape)
    return np.maximum(preferred - clr, 0.0)
