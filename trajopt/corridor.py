"""Safe flight corridors (Liu et al., RA-L 2017) as axis-aligned boxes, one per path segment.

Each box contains its straight path segment with ``inset`` metres to spare (less only where
the bounds are closer), lies
within the world's bounds, and keeps ``margin`` from every obstacle box (exact box-to-box
distance), so any curve inside it keeps the margin. Boxes start as the segment's bounding
box grown by ``inset`` (a segment whose seed box is not free is split in two, recursively)
and are then grown face by face by the exact largest free step.
"""

from __future__ import annotations

import itertools

import numpy as np
from quadlab.maps import World
from quadlab.trajopt.errors import TrajoptError


def box_distance(box: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """(K,) exact distance between the (6,) box and each of the (K, 6) boxes (0 if they meet)."""
    if len(boxes) == 0:
        return np.zeros(0)
    gap = np.maximum(np.maximum(boxes[:, 0::2] - box[1::2], box[0::2] - boxes[:, 1::2]), 0.0)
    return np.linalg.norm(gap, axis=1)


def is_free(box: np.ndarray, world: World, margin: float) -> bool:
    """Whether ``box`` lies within the bounds and keeps ``margin`` from every obstacle."""
    inside = np.all(box[0::2] >= world.lower - 1e-12) and np.all(box[1::2] <= world.upper + 1e-12)
    d = box_distance(box, world.obstacles)
    return bool(inside and (len(d) == 0 or d.min() >= margin - 1e-9))


def _max_push(
    box: np.ndarray, axis: int, side: int, obstacles: np.ndarray, margin: float, limit: float
) -> float:
    """Largest move (<= limit) of one face outward keeping ``margin`` (exact)."""
    lo, hi = box[0::2], box[1::2]
    others = [a for a in range(3) if a != axis]
    best = limit
    if len(obstacles):
        olo, ohi = obstacles[:, 0::2], obstacles[:, 1::2]
        g = np.maximum(np.maximum(olo[:, others] - hi[others], lo[others] - ohi[:, others]), 0.0)
        rest = margin**2 - np.sum(g**2, axis=1)
        near = rest > 0
        if side > 0:
            ahead = olo[:, axis] >= hi[axis] - 1e-12
            cand = olo[:, axis] - np.sqrt(np.where(near, rest, 0.0)) - hi[axis]
        else:
            ahead = ohi[:, axis] <= lo[axis] + 1e-12
            cand = lo[axis] - ohi[:, axis] - np.sqrt(np.where(near, rest, 0.0))
        sel = near & ahead
        if sel.any():
            best = min(best, float(cand[sel].min()))
    return max(best - 1e-9, 0.0)  # stay a nanometre clear of the limit


def grow_box(
    box: np.ndarray, world: World, margin: float, max_grow: float = 1.0, rounds: int = 4
) -> np.ndarray:
    """Grow a free box face by face (round robin, ``max_grow`` per face in all) while it stays free."""
    b = box.astype(float).copy()
    budget = np.full(6, max_grow)
    step = max_grow / rounds
    obstacles = world.obstacles
    for _ in range(rounds):
        for axis in range(3):
            for side, idx in ((1, 2 * axis + 1), (-1, 2 * axis)):
                bound = world.upper[axis] - b[idx] if side > 0 else b[idx] - world.lower[axis]
                limit = min(step, budget[idx], max(bound, 0.0))
                move = _max_push(b, axis, side, obstacles, margin, limit)
                b[idx] += side * move
                budget[idx] -= move
    return b


def build_corridor(
    world: World,
    path: np.ndarray,
    margin: float,
    inset: float = 0.01,
    max_grow: float = 1.0,
    max_depth: int = 12,
) -> tuple[np.ndarray, list[np.ndarray]]:
    """(waypoints (K, 3), one box per segment) for a path whose segments keep the margin.

    Raises:
        TrajoptError: a segment cannot be covered (it comes too close to an obstacle or the
            bounds to leave ``inset`` of room), naming where.
    """
    pts = [np.asarray(path[0], dtype=float)]
    boxes: list[np.ndarray] = []

    def cover(a: np.ndarray, b: np.ndarray, depth: int) -> None:
        seed = np.empty(6)
        seed[0::2] = np.maximum(np.minimum(a, b) - inset, world.lower)
        seed[1::2] = np.minimum(np.maximum(a, b) + inset, world.upper)
        if is_free(seed, world, margin):
            boxes.append(grow_box(seed, world, margin, max_grow))
            pts.append(b)
            return
        if depth >= max_depth or np.linalg.norm(b - a) < 1e-3:
            raise TrajoptError(
                f"no free corridor around the path near {np.round(a, 3).tolist()}: keeping {margin:g} m from "
                f"obstacles and {inset:g} m of room is impossible there (plan with a larger margin)"
            )
        m = 0.5 * (a + b)
        cover(a, m, depth + 1)
        cover(m, b, depth + 1)

    for a, b in zip(np.asarray(path[:-1], float), np.asarray(path[1:], float), strict=True):
        cover(a, b, 0)
    return np.array(pts), boxes


def grow_corridor(
    world: World,
    path: np.ndarray,
    margin: float,
    *,
    max_grow: float = 2.5,
    spacing: float = 0.02,
    overlap: float = 0.1,
    max_boxes: int = 31,
    min_overlap: float = 0.01,
) -> tuple[np.ndarray, np.ndarray]:
    """(joins (S - 1, 3), boxes (S, 6)): few large free boxes covering ``path`` in order.

    Walking along the path (resampled every ``spacing`` m), a box is grown from the
    bounding box of the longest free stretch of path ahead of the current point (``grow_box``, exact, so it keeps ``margin`` from every obstacle and stays in the
    room) and the walk goes on while the path stays inside it; the next box grows from the
    point ``overlap`` m back along the path inside the last one, which is also the join
    the optimiser starts from. A path of straight segments keeping more than ``margin``
    gives boxes that each overlap the next (the join lies inside both), by at least
    ``min_overlap`` m in every axis (a trajectory keeps a budget from both boxes' faces at
    the join: boxes that only touch, e.g. one below a path that runs along its top face and
    one above it, leave it none).

    Raises:
        TrajoptError: a path point is not ``margin`` clear (naming it), more than
            ``max_boxes`` boxes would be needed, or two boxes overlap by less than
            ``min_overlap`` (naming where).
    """
    pts = np.asarray(path, dtype=float)
    dense = [pts[0]]
    for a, b in itertools.pairwise(pts):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / spacing)))
        dense += list(a + (b - a) * (np.arange(1, n + 1) / n)[:, None])
    dense = np.array(dense)
    clr = world.clearance(dense)
    if clr.min() <= margin:
        k = int(np.argmin(clr))
        raise TrajoptError(
            f"the path point {np.round(dense[k], 3).tolist()} is {clr[k]:.3f} m from an obstacle: a "
            f"corridor keeping {margin:g} m needs a path clear by more (plan with a larger margin)"
        )
    back = max(1, round(overlap / spacing))
    boxes: list[np.ndarray] = []
    joins: list[np.ndarray] = []
    i = 0
    while True:
        seed = _longest_free_chunk(dense, i, world, margin)
        box = grow_box(seed, world, margin, max_grow, rounds=8)
        inside = np.all((dense[i:] >= box[0::2] - 1e-9) & (dense[i:] <= box[1::2] + 1e-9), axis=1)
        j = i + (int(np.argmin(inside)) - 1 if not inside.all() else len(inside) - 1)
        boxes.append(box)
        if j >= len(dense) - 1:
            break
        if len(boxes) >= max_boxes:
            raise TrajoptError(
                f"the path needs more than {max_boxes} corridor boxes (it stops near "
                f"{np.round(dense[j], 3).tolist()})"
            )
        i = max(i + 1, j - back)
        joins.append(dense[i])
    lo, hi = box_overlaps(np.array(boxes))
    for k, thick in enumerate(hi - lo):
        if thick.min() < min_overlap:
            raise TrajoptError(
                f"corridor boxes {k} and {k + 1} overlap by only {max(thick.min(), 0.0):.3f} m "
                f"(axis {'xyz'[int(np.argmin(thick))]}) at {np.round(joins[k], 3).tolist()}: "
                f"the free space keeping {margin:g} m is too thin there for a corridor (plan "
                "with a larger margin)"
            )
    return np.array(joins).reshape(-1, 3), np.array(boxes)


def box_overlaps(boxes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """((S - 1, 3), (S - 1, 3)) lower and upper corners of consecutive (S, 6) boxes' overlaps
    (empty where some upper <= lower)."""
    return np.maximum(boxes[:-1, 0::2], boxes[1:, 0::2]), np.minimum(
        boxes[:-1, 1::2], boxes[1:, 1::2]
    )


def _longest_free_chunk(dense: np.ndarray, i: int, world: World, margin: float) -> np.ndarray:
    """The (6,) bounding box of dense[i..k] for the largest k whose box is free (binary
    search over k; dense[i] alone is free)."""

    def bbox(k: int) -> np.ndarray:
        b = np.empty(6)
        b[0::2] = dense[i : k + 1].min(axis=0)
        b[1::2] = dense[i : k + 1].max(axis=0)
        return b

    lo, hi = i, len(dense) - 1
    if is_free(bbox(hi), world, margin):
        return bbox(hi)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if is_free(bbox(mid), world, margin) else (lo, mid)
    return bbox(lo)


def with_end_boxes(
    world: World,
    joins: np.ndarray,
    boxes: np.ndarray,
    start: np.ndarray,
    goal: np.ndarray,
    margin: float,
    *,
    max_grow: float = 1.0,
) -> tuple[np.ndarray, np.ndarray]:
    """(joins, boxes) with a box grown around ``start`` and ``goal`` (``grow_box`` from the
    largest cube centred on each that keeps ``margin``) put first and last where it leaves
    the endpoint more room than the first or last box does: a path's bounding box often
    has its endpoint on a face, where a trajectory that keeps a tracking budget from the
    faces cannot arrive. The new join is the centre of the two boxes' overlap.

    Args:
        joins: (S - 1, 3) and boxes: (S, 6), as ``grow_corridor`` returns them for a path
            from ``start`` to ``goal`` ((3,) m).
    """
    out_b = [np.asarray(b, float) for b in boxes]
    out_j = [np.asarray(j, float) for j in joins]
    for end, point in ((0, np.asarray(start, float)), (-1, np.asarray(goal, float))):
        half = (float(world.clearance(point)) - margin) / np.sqrt(3.0) - 1e-6
        if not half > 0:
            continue
        seed = np.empty(6)
        seed[0::2] = np.maximum(point - min(half, max_grow), world.lower)
        seed[1::2] = np.minimum(point + min(half, max_grow), world.upper)
        box = grow_box(seed, world, margin, max_grow, rounds=8)
        near = out_b[end]
        if _room(box, point) <= _room(near, point) + 1e-9:
            continue
        lo = np.maximum(box[0::2], near[0::2])
        hi = np.minimum(box[1::2], near[1::2])
        if np.any(hi - lo <= 1e-6):
            continue
        if end == 0:
            out_b.insert(0, box)
            out_j.insert(0, 0.5 * (lo + hi))
        else:
            out_b.append(box)
            out_j.append(0.5 * (lo + hi))
    return np.array(out_j).reshape(-1, 3), np.array(out_b)


def _room(box: np.ndarray, point: np.ndarray) -> float:
    """m from ``point`` to the nearest face of ``box`` (negative outside)."""
    return float(min(np.min(point - box[0::2]), np.min(box[1::2] - point)))
