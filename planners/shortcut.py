"""Line-of-sight pruning of a dense path to sparse waypoints, with exact segment checks."""

from __future__ import annotations

import numpy as np
from quadlab.maps import World
from quadlab.maps.clearance import points_clearance, segments_clearance

BERTH_STEP = 0.05
"""m between the points of a shortcut compared with the dense path's berth."""


def shortcut_path(
    world: World,
    path: np.ndarray,
    margin: float,
    preferred_clearance: float | None = None,
    slack: float = 0.05,
) -> np.ndarray:
    """Greedy line-of-sight pruning.

    From each kept vertex, jump to the farthest later vertex that the straight segment
    reaches while keeping ``margin`` (exact clearance), so the result is never longer than
    the input and keeps the margin wherever the input did. With ``preferred_clearance`` a
    shortcut must also keep the berth the dense path gave: each of its points (every
    BERTH_STEP m) keeps ``min(preferred_clearance, clearance of the nearest vertex it
    replaces) - slack``, so a wide-berth path stays wide.

    Args:
        world: the World.
        path: (N, 3) dense path, m, that keeps ``margin``.
        margin: obstacle clearance, m.
        preferred_clearance: the berth to keep where the dense path kept it, m (None: none).
        slack: m the berth may shrink by.

    Returns:
        (M, 3) waypoints, M <= N, same first and last point.
    """
    p = np.asarray(path, dtype=float)
    if len(p) <= 2:
        return p.copy()
    boxes = world.obstacles
    berth = None
    if preferred_clearance is not None:
        berth = np.minimum(np.asarray(points_clearance(p, boxes)), preferred_clearance) - slack
    keep = [0]
    i = 0
    while i < len(p) - 1:
        js = np.arange(i + 1, len(p))
        clr = segments_clearance(np.broadcast_to(p[i], (len(js), 3)), p[js], boxes)
        ok = js[clr >= margin]
        nxt = i + 1  # the next vertex is always reachable
        for j in ok[::-1]:
            if j == i + 1 or berth is None or _keeps_berth(p, berth, i, j, boxes):
                nxt = int(j)
                break
        i = nxt
        keep.append(i)
    return p[keep]


def _keeps_berth(p: np.ndarray, berth: np.ndarray, i: int, j: int, boxes: np.ndarray) -> bool:
    """Whether every point of the segment p[i] -> p[j] keeps the berth of its nearest vertex
    among p[i..j]."""
    n = max(2, int(np.ceil(np.linalg.norm(p[j] - p[i]) / BERTH_STEP)) + 1)
    q = p[i] + (p[j] - p[i]) * np.linspace(0.0, 1.0, n)[:, None]
    sub = p[i : j + 1]
    nearest = np.argmin(((q[:, None, :] - sub[None, :, :]) ** 2).sum(axis=2), axis=1)
    return bool(np.all(np.asarray(points_clearance(q, boxes)) >= berth[i + nearest]))
