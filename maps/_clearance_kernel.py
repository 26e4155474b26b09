"""Exact point clearance to boxes, compiled with numba: one point (for per-state callbacks
such as OMPL's validity check, about a microsecond) and many points (the body of
:func:`quadlab.maps.clearance.points_clearance`). Tests check them against the definition
(brute force), fcl's distances and the numpy closed form for segments at zero length.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def point_clearance(x: float, y: float, z: float, boxes: np.ndarray) -> float:
    """Signed distance (m) from (x, y, z) to the nearest of the (K, 6) boxes (inf if K = 0)."""
    best = np.inf
    for k in range(boxes.shape[0]):
        qx = max(boxes[k, 0] - x, x - boxes[k, 1])
        qy = max(boxes[k, 2] - y, y - boxes[k, 3])
        qz = max(boxes[k, 4] - z, z - boxes[k, 5])
        ox = max(qx, 0.0)
        oy = max(qy, 0.0)
        oz = max(qz, 0.0)
        d = np.sqrt(ox * ox + oy * oy + oz * oz) + min(max(qx, max(qy, qz)), 0.0)
        if d < best:
            best = d
    return best


@njit(cache=True)
def points_clearance_kernel(p: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """(N,) signed distances (m) from the (N, 3) points to the nearest of the (K, 6) boxes."""
    out = np.empty(p.shape[0])
    for i in range(p.shape[0]):
        out[i] = point_clearance(p[i, 0], p[i, 1], p[i, 2], boxes)
    return out
