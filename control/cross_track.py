"""The cross-track error: how far a flown position is off its reference path, not how far
behind on it (the part of a tracking error that costs clearance)."""

from __future__ import annotations

import numpy as np


def cross_track(positions: np.ndarray, path: np.ndarray) -> np.ndarray:
    """(N, 3) m: each of ``positions`` (N, 3) minus its nearest point of ``path`` (M, 3),
    the points of a densely sampled reference (the cross-track error: how far off the
    path, not how far behind on it)."""
    from scipy.spatial import cKDTree

    if len(positions) == 0 or len(path) == 0:
        return np.zeros((len(positions), 3))
    return positions - path[cKDTree(path).query(positions)[1]]
