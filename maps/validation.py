"""Checks of World contents: structural checks at construction, map problems on request."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from quadlab.maps.errors import MapError

if TYPE_CHECKING:
    from quadlab.maps.world import World


def _shape_check(w: World, name: str, arr: object, shape: tuple[int, ...]) -> None:
    if not isinstance(arr, np.ndarray) or arr.dtype != float:
        raise MapError(w.name, name, f"expected a float numpy array, got {type(arr).__name__}")
    if arr.shape != shape and not (shape[0] == -1 and arr.ndim == 2 and arr.shape[1] == 6):
        raise MapError(w.name, name, f"expected shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise MapError(w.name, name, "coordinates must be finite numbers")


def check_world_arrays(w: World) -> None:
    """Raise MapError unless the World's arrays have the documented shapes and are sane."""
    _shape_check(w, "bounds.extents", w.bounds, (6,))
    if np.any(w.bounds[1::2] <= w.bounds[0::2]):
        raise MapError(w.name, "bounds.extents", f"zero-volume bounds {w.bounds.tolist()}")
    _shape_check(w, "blocks", w.blocks, (-1, 6))
    if np.any(w.blocks[:, 1::2] < w.blocks[:, 0::2]):
        raise MapError(w.name, "blocks", "block extents must be sorted (min <= max per axis)")
    for key in ("start", "goal"):
        p = getattr(w, key)
        if p is None:
            continue
        _shape_check(w, key, p, (3,))
        if not np.all((p >= w.lower) & (p <= w.upper)):
            raise MapError(w.name, key, f"{p.tolist()} lies outside the bounds {w.bounds.tolist()}")
    if w.resolution is not None:
        _shape_check(w, "resolution", w.resolution, (3,))
        if np.any(w.resolution <= 0):
            raise MapError(w.name, "resolution", f"must be positive, got {w.resolution.tolist()}")
    if w.margin is not None and not (np.isfinite(w.margin) and w.margin >= 0):
        raise MapError(w.name, "margin", f"must be a finite number >= 0, got {w.margin}")
    if w.colors and len(w.colors) != len(w.blocks):
        raise MapError(w.name, "blocks", "one colour entry per block expected")


def map_problems(w: World, margin: float = 0.0) -> list[str]:
    """Problems that make a structurally valid map unusable for planning.

    Reports a start or goal inside an obstacle, or within ``margin`` (m) of one.

    Returns:
        A list of one-line descriptions, empty when the map is fine.
    """
    problems = []
    for key in ("start", "goal"):
        p = getattr(w, key)
        if p is None:
            continue
        c = float(w.clearance(p))
        if c < margin or (margin == 0.0 and c <= 0.0):
            where = "inside an obstacle" if c <= 0 else f"within the margin {margin:g} m"
            problems.append(f"{key} {p.tolist()} lies {where} (clearance {c:.3f} m)")
    return problems
