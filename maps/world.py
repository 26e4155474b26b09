"""The world model: axis-aligned bounds, box obstacles, optional start, goal and planner fields.

Layout conventions (SI units, metres):

* ``bounds`` is a (6,) array ``[xmin, xmax, ymin, ymax, zmin, zmax]``, the region the
  vehicle's *centre* may occupy. Margins never apply to the bounds.
* ``blocks`` is an (M, 6) array of obstacle boxes in the same layout, each axis pair sorted
  (min <= max).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np


@dataclass(frozen=True, eq=False)
class World:
    """A box world in the flightsim / RotorPy JSON format.

    Attributes:
        bounds: (6,) ``[xmin, xmax, ymin, ymax, zmin, zmax]`` in m.
        blocks: (M, 6) obstacle extents in m, axis pairs sorted.
        colors: per-block colour exactly as the file gave it (None, a list or a name).
        start: (3,) start position in m, or None.
        goal: (3,) goal position in m, or None.
        resolution: (3,) grid resolution in m some course files carry, or None.
        margin: obstacle margin in m some course files carry, or None.
        name: bundled name or file stem, for messages.
        extras: top-level fields quadlab does not interpret, kept for the round trip.
        block_extras: per-block fields other than ``extents`` and ``color``.
    """

    bounds: np.ndarray
    blocks: np.ndarray
    colors: tuple[Any, ...] = ()
    start: np.ndarray | None = None
    goal: np.ndarray | None = None
    resolution: np.ndarray | None = None
    margin: float | None = None
    name: str = "world"
    extras: dict[str, Any] = field(default_factory=dict)
    block_extras: tuple[dict[str, Any], ...] = ()

    def __post_init__(self) -> None:
        from quadlab.maps.validation import check_world_arrays

        check_world_arrays(self)
        if not self.colors:
            object.__setattr__(self, "colors", (None,) * len(self.blocks))
        if not self.block_extras:
            object.__setattr__(self, "block_extras", ({},) * len(self.blocks))
        for arr in (self.bounds, self.blocks, self.start, self.goal, self.resolution):
            if arr is not None:
                arr.flags.writeable = False

    # ------------------------------------------------------------------ geometry
    @property
    def lower(self) -> np.ndarray:
        """(3,) lower corner of the bounds, m."""
        return self.bounds[0::2]

    @property
    def upper(self) -> np.ndarray:
        """(3,) upper corner of the bounds, m."""
        return self.bounds[1::2]

    @property
    def size(self) -> np.ndarray:
        """(3,) edge lengths of the bounds, m."""
        return self.upper - self.lower

    @property
    def obstacles(self) -> np.ndarray:
        """(K, 6) distinct obstacle boxes (exact duplicates removed), for collision checks."""
        if len(self.blocks) == 0:
            return self.blocks
        return np.unique(self.blocks, axis=0)

    def contains(self, points: np.ndarray, tol: float = 0.0) -> np.ndarray:
        """Whether each of the (N, 3) points (or one (3,) point) lies within the bounds."""
        p = np.asarray(points, dtype=float)
        return np.all((p >= self.lower - tol) & (p <= self.upper + tol), axis=-1)

    def clearance(self, points: np.ndarray) -> np.ndarray:
        """Exact signed distance (m) from points to the nearest obstacle surface.

        Args:
            points: (N, 3) or (3,) positions in m.

        Returns:
            (N,) array (or a float for one point): positive outside every box, negative
            inside one, ``inf`` in a world without obstacles.
        """
        from quadlab.maps.clearance import points_clearance

        return points_clearance(points, self.obstacles)

    def segment_clearance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Exact minimum signed clearance (m) of straight segments a[i] -> b[i], (N,) array."""
        from quadlab.maps.clearance import segments_clearance

        return segments_clearance(a, b, self.obstacles)

    def path_clearance(self, path: np.ndarray) -> float:
        """Exact minimum signed clearance (m) of the polyline through the (N, 3) points."""
        from quadlab.maps.clearance import polyline_clearance

        return polyline_clearance(path, self.obstacles)

    # ------------------------------------------------------------------ variants
    def with_endpoints(self, start: np.ndarray | None, goal: np.ndarray | None) -> World:
        """A copy with another start and goal (None keeps the current one)."""
        s = self.start if start is None else np.array(start, dtype=float)
        g = self.goal if goal is None else np.array(goal, dtype=float)
        return replace(self, start=s, goal=g)

    # ------------------------------------------------------------------ format
    def to_dict(self) -> dict[str, Any]:
        """The flightsim / RotorPy JSON document of this world (extra fields kept)."""
        from quadlab.maps.io import world_to_dict

        return world_to_dict(self)

    def to_json(self, indent: int | None = 2) -> str:
        """The world as JSON text (``Infinity`` tokens kept as Python's json writes them)."""
        import json

        return json.dumps(self.to_dict(), indent=indent)

    def save(self, path: str) -> None:
        """Write the world to ``path`` as JSON."""
        from pathlib import Path

        Path(path).write_text(self.to_json() + "\n", encoding="utf-8")

    def __repr__(self) -> str:
        sz = "x".join(f"{s:g}" for s in self.size)
        return f"World({self.name!r}, {sz} m, {len(self.blocks)} blocks)"
