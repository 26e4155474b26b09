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
    """(nx, ny, nz) ``max(0, preferred - clearance)`` (m) of each voxel centre: the exact
    distance to the nearest box (0 inside one; 0 deficit where the map has no obstacles).

    Only the voxels within ``preferred`` of a box are visited, box by box, so the cost is
    that of the boxes' neighbourhoods, not of the whole grid."""
    w = grid.world
    res = grid.resolution
    axes = [w.lower[a] + res[a] * (np.arange(grid.shape[a]) + 0.5) for a in range(3)]
    clr = np.full(grid.shape, np.inf)
    for b in w.obstacles:
        lo = np.clip(np.floor((b[0::2] - preferred - w.lower) / res).astype(int), 0, None)
        hi = np.minimum(np.ceil((b[1::2] + preferred - w.lower) / res).astype(int), grid.shape)
        if np.any(hi <= lo):
            continue
        gap = [
            np.maximum(
                np.maximum(b[2 * a] - axes[a][lo[a] : hi[a]], 0.0),
                axes[a][lo[a] : hi[a]] - b[2 * a + 1],
            )
            for a in range(3)
        ]
        dist = np.sqrt(
            gap[0][:, None, None] ** 2 + gap[1][None, :, None] ** 2 + gap[2][None, None, :] ** 2
        )
        sub = clr[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]]
        np.minimum(sub, dist, out=sub)
    return np.maximum(preferred - clr, 0.0)
