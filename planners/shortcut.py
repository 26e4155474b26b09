"""Line-of-sight pruning of a dense path to sparse waypoints, with exact segment checks."""

from __future__ import annotations

import numpy as np
from quadlab.maps import World
from quadlab.maps.clearance import segments_clearance


def shortcut_path(world: World, path: np.ndarray, margin: float) -> np.ndarray:
    """Greedy line-of-sight pruning.

    From each kept vertex, jump to the farthest later vertex that the straight segment
    reaches while keeping ``margin`` (exact clearance), so the result is never longer than
    the input and keeps the margin wherever the input did.

    Args:
        world: the World.
        path: (N, 3) dense path, m, that keeps ``margin``.
        margin: obstacle clearance, m.

    Returns:
        (M, 3) waypoints, M <= N, same first and last point.
    """
    p = np.asarray(path, dtype=float)
    if len(p) <= 2:
        return p.copy()
    boxes = world.obstacles
    keep = [0]
    i = 0
    while i < len(p) - 1:
        js = np.arange(i + 1, len(p))
        clr = segments_clearance(np.broadcast_to(p[i], (len(js), 3)), p[js], boxes)
        ok = js[clr >= margin]
        i = int(ok.max()) if len(ok) else i + 1  # the next vertex is always reachable
        keep.append(i)
    return p[keep]
