"""The low-altitude cost: height of each voxel above the floor or the obstacle below it.

Surveillance flights (the report's future work) should stay near the ground unless an
obstacle forces them up. The graph search adds ``weight * height`` per metre flown, so the
edge cost becomes ``length * (1 + weight * mean height of its two voxels)`` (weight in 1/m).
"""

from __future__ import annotations

import numpy as np
from quadlab.maps import OccupancyGrid


def height_above_support(grid: OccupancyGrid) -> np.ndarray:
    """(nx, ny, nz) height (m) of each voxel centre above the highest surface below it.

    The surface is the top of an obstacle box whose footprint contains the voxel centre's
    (x, y) and whose top is at or below the centre, or else the bounds' floor.
    """
    w = grid.world
    axes = [w.lower[a] + grid.resolution[a] * (np.arange(grid.shape[a]) + 0.5) for a in range(3)]
    support = np.full(grid.shape, w.lower[2])
    for b in w.obstacles:
        ii = np.nonzero((axes[0] >= b[0]) & (axes[0] <= b[1]))[0]
        jj = np.nonzero((axes[1] >= b[2]) & (axes[1] <= b[3]))[0]
        kk = np.nonzero(axes[2] >= b[5])[0]
        if len(ii) and len(jj) and len(kk):
            sl = np.s_[ii[0] : ii[-1] + 1, jj[0] : jj[-1] + 1, kk[0] :]
            support[sl] = np.maximum(support[sl], b[5])
    return np.maximum(axes[2][None, None, :] - support, 0.0)
