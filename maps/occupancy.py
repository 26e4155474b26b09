"""Occupancy grids over a World at a resolution and an obstacle margin.

Grid convention (the flightsim one): the grid's origin is the lower corner of the bounds;
voxel ``(i, j, k)`` covers ``origin + res * [idx, idx + 1)`` per axis and its centre is
``origin + res * (idx + 0.5)``; the shape is ``ceil(size / res)`` per axis.

A voxel is *occupied* when its cube comes within ``margin`` of a box (the cube overlaps the
box inflated by a ball of radius ``margin``), or when its centre lies outside the bounds.
Because the straight move between the centres of two face-, edge- or corner-neighbours
stays inside the union of the two cubes, a move between free neighbours keeps the margin.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from quadlab.maps.errors import MapError
from quadlab.maps.world import World

MAX_VOXELS = 40_000_000
"""Largest grid built (voxels); a finer request is refused before anything is allocated.
A graph search needs about 17 bytes per voxel, so this caps a search near 700 MB."""


def _resolution(world: World, resolution: float | np.ndarray) -> np.ndarray:
    res = np.broadcast_to(np.asarray(resolution, dtype=float), (3,)).copy()
    if not np.all(np.isfinite(res)) or np.any(res <= 0):
        raise MapError(world.name, "resolution", f"must be positive and finite, got {res.tolist()}")
    return res


def grid_shape(world: World, resolution: float | np.ndarray) -> tuple[int, int, int]:
    """Voxel counts per axis for ``resolution`` (m, scalar or (3,)), checked against MAX_VOXELS."""
    res = _resolution(world, resolution)
    n = np.ceil(world.size / res - 1e-9).astype(np.int64)
    n = np.maximum(n, 1)
    total = float(np.prod(n.astype(float)))
    if total > MAX_VOXELS:
        raise MapError(
            world.name,
            "resolution",
            f"{res.tolist()} m needs {total:.3g} voxels, more than the {MAX_VOXELS:.0e} allowed",
        )
    return int(n[0]), int(n[1]), int(n[2])


@dataclass(frozen=True, eq=False)
class OccupancyGrid:
    """A boolean voxel grid.

    Attributes:
        world: the World it was built from.
        resolution: (3,) voxel edge lengths, m.
        margin: obstacle margin, m.
        occupied: (nx, ny, nz) bool array, True where the vehicle's centre may not be.
    """

    world: World
    resolution: np.ndarray
    margin: float
    occupied: np.ndarray

    @classmethod
    def build(cls, world: World, resolution: float | np.ndarray, margin: float) -> OccupancyGrid:
        """Build the grid of ``world`` at ``resolution`` (m) with obstacle ``margin`` (m)."""
        if not (np.isfinite(margin) and margin >= 0):
            raise MapError(world.name, "margin", f"must be a finite number >= 0, got {margin}")
        res = _resolution(world, resolution)
        shape = grid_shape(world, res)
        occ = np.zeros(shape, dtype=bool)
        lo = world.lower
        axes = [lo[a] + res[a] * (np.arange(shape[a]) + 0.5) for a in range(3)]
        for a in range(3):  # centres outside the bounds
            out = axes[a] > world.upper[a] + 1e-12
            idx = [slice(None)] * 3
            idx[a] = out
            occ[tuple(idx)] = True
        m2 = margin * margin
        for box in world.obstacles:
            gaps, sl = [], []
            for a in range(3):
                g = np.maximum.reduce(
                    [
                        np.zeros(shape[a]),
                        box[2 * a] - (axes[a] + res[a] / 2),
                        (axes[a] - res[a] / 2) - box[2 * a + 1],
                    ]
                )
                near = np.nonzero(g <= margin)[0]
                if len(near) == 0:
                    break
                sl.append(slice(near[0], near[-1] + 1))
                gaps.append(g[near[0] : near[-1] + 1] ** 2)
            else:
                d2 = gaps[0][:, None, None] + gaps[1][None, :, None] + gaps[2][None, None, :]
                occ[sl[0], sl[1], sl[2]] |= d2 <= m2
        occ.flags.writeable = False
        return cls(world=world, resolution=res, margin=float(margin), occupied=occ)

    @property
    def shape(self) -> tuple[int, int, int]:
        """(nx, ny, nz) voxel counts."""
        return self.occupied.shape  # type: ignore[return-value]

    @property
    def origin(self) -> np.ndarray:
        """(3,) metric position of the grid's lower corner, m."""
        return self.world.lower

    def index_to_metric(self, index: np.ndarray) -> np.ndarray:
        """Voxel centres, m: (N, 3) (or (3,)) integer indices to metric positions."""
        return self.origin + self.resolution * (np.asarray(index) + 0.5)

    def metric_to_index(self, points: np.ndarray) -> np.ndarray:
        """Indices of the voxels containing (N, 3) (or (3,)) points, clipped into the grid."""
        idx = np.floor((np.asarray(points, dtype=float) - self.origin) / self.resolution)
        return np.clip(idx, 0, np.array(self.shape) - 1).astype(np.int64)

    def is_free(self, index: np.ndarray) -> np.ndarray:
        """Whether the voxels at (N, 3) (or (3,)) integer indices are free (False outside)."""
        idx = np.asarray(index, dtype=np.int64)
        inside = np.all((idx >= 0) & (idx < np.array(self.shape)), axis=-1)
        c = np.clip(idx, 0, np.array(self.shape) - 1)
        return inside & ~self.occupied[c[..., 0], c[..., 1], c[..., 2]]
