"""Figures: planned path, trajectory and flown path over the obstacles; position and velocity
against time (the report's Figures 4 and 5); matplotlib is imported when called."""

from __future__ import annotations

from typing import Any

import numpy as np
from quadlab.maps import World, plot_world


def flight_figure(
    world: World, path: np.ndarray, trajectory: Any, log: Any = None, title: str = ""
):
    """3-D view and top view of the planned path, trajectory and flown path; returns the figure."""
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(12, 5.5))
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    plot_world(world, ax=ax3)
    t = np.linspace(0, trajectory.duration, max(200, int(trajectory.duration * 100)))
    ref = trajectory.evaluate(t)
    ax2 = fig.add_subplot(1, 2, 2)
    for b in world.blocks:
        ax2.add_patch(plt.Rectangle((b[0], b[2]), b[1] - b[0], b[3] - b[2], color="0.6", alpha=0.5))
    for ax, proj in ((ax3, slice(0, 3)), (ax2, slice(0, 2))):
        ax.plot(*path[:, proj].T, "k.--", lw=0.8, ms=3, label="planned path")
        ax.plot(*ref[:, proj].T, color="tab:blue", lw=1.5, label="trajectory")
        if log is not None:
            ax.plot(*log.positions[:, proj].T, color="tab:red", lw=1.2, label="flown")
    ax2.set_xlim(world.lower[0], world.upper[0])
    ax2.set_ylim(world.lower[1], world.upper[1])
    ax2.set_aspect("equal")
    ax2.set_xlabel("x (m)")
    ax2.set_ylabel("y (m)")
    ax2.set_title("top view")
    ax2.legend(loc="best", fontsize=8)
    fig.suptitle(title or world.name)
    fig.tight_layout()
    return fig


def time_series_figure(log: Any, title: str = ""):
    """Commanded and flown position and velocity against time (the report's Figure 5)."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for i, c in enumerate("xyz"):
        col = f"C{i}"
        axes[0].plot(log.t, log.reference[:, i], "--", color=col, lw=1)
        axes[0].plot(log.t, log.states[:, i], color=col, lw=1.3, label=c)
        axes[1].plot(log.t, log.reference[:, 3 + i], "--", color=col, lw=1)
        axes[1].plot(log.t, log.states[:, 3 + i], color=col, lw=1.3, label=f"v{c}")
    axes[0].set_ylabel("position (m)")
    axes[1].set_ylabel("velocity (m/s)")
    axes[1].set_xlabel("t (s)  (dashed: commanded)")
    for ax in axes:
        ax.legend(loc="best", fontsize=8)
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    return fig
