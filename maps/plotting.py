"""Drawing worlds on matplotlib 3-D axes (matplotlib is imported when a function is called)."""

from __future__ import annotations

from typing import Any

import numpy as np
from quadlab.maps.world import World

_DEFAULT_COLOR = (0.55, 0.55, 0.6)


def block_rgb(color: Any) -> tuple[float, float, float]:
    """An RGB triple in [0, 1] for a colour as map files give it (None, 0-1, 0-255, a name)."""
    from matplotlib.colors import to_rgb

    if color is None:
        return _DEFAULT_COLOR
    if isinstance(color, str):
        try:
            return to_rgb(color)
        except ValueError:
            return _DEFAULT_COLOR
    c = np.asarray(color, dtype=float).ravel()[:3]
    if c.size != 3 or not np.all(np.isfinite(c)):
        return _DEFAULT_COLOR
    if c.max() > 1.0:
        c = c / 255.0
    return tuple(np.clip(c, 0.0, 1.0))  # type: ignore[return-value]


def _box_faces(e: np.ndarray) -> list[np.ndarray]:
    x0, x1, y0, y1, z0, z1 = e
    v = np.array([[x, y, z] for z in (z0, z1) for y in (y0, y1) for x in (x0, x1)])
    idx = [(0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5)]
    return [v[list(f)] for f in idx]


def plot_world(world: World, ax: Any = None, alpha: float = 0.35, show_endpoints: bool = True):
    """Draw the bounds, boxes, start and goal of ``world`` on a 3-D axis.

    Args:
        world: the World.
        ax: an existing 3-D axis, or None for a new figure.
        alpha: face opacity of the boxes.
        show_endpoints: mark start (green) and goal (red).

    Returns:
        (figure, axis), so callers can add paths and trajectories.
    """
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    if ax is None:
        fig = plt.figure(figsize=(7, 6))
        ax = fig.add_subplot(111, projection="3d")
    else:
        fig = ax.figure
    faces, colors = [], []
    for e, c in zip(world.blocks, world.colors, strict=True):
        rgb = block_rgb(c)
        for f in _box_faces(e):
            faces.append(f)
            colors.append((*rgb, alpha))
    if faces:
        ax.add_collection3d(
            Poly3DCollection(faces, facecolors=colors, edgecolors=(0, 0, 0, 0.3), linewidths=0.3)
        )
    lo, hi = world.lower, world.upper
    for f in _box_faces(world.bounds):
        loop = np.vstack([f, f[:1]])
        ax.plot(loop[:, 0], loop[:, 1], loop[:, 2], color="k", lw=0.4, alpha=0.4)
    if show_endpoints:
        if world.start is not None:
            ax.scatter(*world.start, color="green", s=30, label="start")
        if world.goal is not None:
            ax.scatter(*world.goal, color="red", s=30, label="goal")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(tuple(np.maximum(hi - lo, 1e-6)))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title(world.name)
    return fig, ax
