"""Scalar exact point clearance for per-state callbacks (OMPL validity), compiled with numba.

Same definition as :func:`quadlab.maps.clearance.points_clearance`, specialised to one
point so a C++ planner's callback costs about a microsecond; tests cross-check the two.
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
