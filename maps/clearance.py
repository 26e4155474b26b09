"""Exact signed clearance of points and straight segments to axis-aligned boxes.

All functions take boxes as a (K, 6) array ``[xmin, xmax, ymin, ymax, zmin, zmax]`` with
sorted axis pairs, and return distances in metres: positive outside every box, negative
inside one (minus the depth to the nearest face), ``inf`` when there are no boxes.
Everything is closed form and vectorised over points/segments and boxes; no sampling.
"""

from __future__ import annotations

import numpy as np
from quadlab.maps._clearance_kernel import points_clearance_kernel
from quadlab.maps.errors import CollisionError

_CHUNK = 1_000_000  # segment x box pairs evaluated at once, bounds memory


def _as_points(p: np.ndarray, name: str) -> np.ndarray:
    a = np.asarray(p, dtype=float)
    if a.ndim == 1:
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] != 3:
        raise CollisionError(f"{name}: expected shape (N, 3) or (3,), got {np.shape(p)}")
    if not np.all(np.isfinite(a)):
        raise CollisionError(f"{name}: coordinates must be finite")
    return a


def _chunks(n: int, k: int) -> range:
    step = max(1, _CHUNK // max(k, 1))
    return range(0, n, step)


def points_clearance(points: np.ndarray, boxes: np.ndarray) -> np.ndarray | float:
    """Signed distance from each point to the nearest box.

    Args:
        points: (N, 3) or (3,) positions, m.
        boxes: (K, 6) boxes.

    Returns:
        (N,) distances, or a float when a single (3,) point was given.
    """
    single = np.ndim(points) == 1
    p = _as_points(points, "points")
    out = points_clearance_kernel(np.ascontiguousarray(p), np.ascontiguousarray(boxes, float))
    return float(out[0]) if single else out


def _segment_box_outside(a: np.ndarray, d: np.ndarray, lo: np.ndarray, hi: np.ndarray):
    """Unsigned distance of segments a + t d, t in [0, 1], to boxes; shapes (S,1,3),(K,3)."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t_lo = np.where(d != 0, (lo - a) / d, 0.0)
        t_hi = np.where(d != 0, (hi - a) / d, 0.0)
    shape = np.broadcast_shapes(t_lo.shape)
    ends = np.broadcast_to(np.array([0.0, 1.0]), (*shape[:-1], 2))
    t = np.sort(np.clip(np.concatenate([ends, t_lo, t_hi], axis=-1), 0.0, 1.0), axis=-1)
    tl, tr = t[..., :-1], t[..., 1:]  # (S, K, 7) intervals
    mid = 0.5 * (tl + tr)
    x_mid = a[..., None, :] + mid[..., None] * d[..., None, :]  # (S, K, 7, 3)
    below = x_mid < lo[:, None, :]
    above = x_mid > hi[:, None, :]
    c = np.where(
        below,
        lo[:, None, :] - a[..., None, :],
        np.where(above, a[..., None, :] - hi[:, None, :], 0.0),
    )
    s = np.where(below, -d[..., None, :], np.where(above, d[..., None, :], 0.0))
    qa = (s * s).sum(-1)
    qb = 2.0 * (c * s).sum(-1)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t_star = np.where(qa > 0, -qb / (2.0 * qa), tl)
    t_star = np.clip(t_star, tl, tr)
    x = a[..., None, :] + t_star[..., None] * d[..., None, :]
    gap = np.maximum(np.maximum(lo[:, None, :] - x, x - hi[:, None, :]), 0.0)
    return np.sqrt((gap * gap).sum(-1).min(-1))  # (S, K)


_PAIRS = np.array([(i, j) for i in range(6) for j in range(i + 1, 6)])


def _segment_box_inside(a: np.ndarray, d: np.ndarray, lo: np.ndarray, hi: np.ndarray):
    """(hit, depth): whether segments meet boxes and the min signed distance where they do."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t1 = (lo - a) / d
        t2 = (hi - a) / d
    par = d == 0
    inside_slab = (a >= lo) & (a <= hi)
    tnear = np.where(par, np.where(inside_slab, -np.inf, np.inf), np.minimum(t1, t2))
    tfar = np.where(par, np.where(inside_slab, np.inf, -np.inf), np.maximum(t1, t2))
    t_in = np.maximum(tnear.max(-1), 0.0)
    t_out = np.minimum(tfar.min(-1), 1.0)
    hit = t_in <= t_out
    t_in = np.where(hit, t_in, 0.0)  # keep the entries of missed boxes finite
    t_out = np.where(hit, t_out, 0.0)
    # Inside the box the signed distance is max of 6 lines f_k(t) = c_k + s_k t.
    cc = np.concatenate([np.broadcast_to(lo - a, t1.shape), np.broadcast_to(a - hi, t1.shape)], -1)
    ss = np.concatenate([np.broadcast_to(-d, t1.shape), np.broadcast_to(d, t1.shape)], -1)
    ci, cj = cc[..., _PAIRS[:, 0]], cc[..., _PAIRS[:, 1]]
    si, sj = ss[..., _PAIRS[:, 0]], ss[..., _PAIRS[:, 1]]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        tx = np.where(si != sj, (cj - ci) / (si - sj), t_in[..., None])
    tin, tout = t_in[..., None], t_out[..., None]
    tx = np.where((tx >= tin) & (tx <= tout), tx, tin)
    cand = np.concatenate([tin, tout, tx], -1)  # (S, K, 17)
    g = (cc[..., None, :] + cand[..., None] * ss[..., None, :]).max(-1)
    return hit, g.min(-1)


def segments_clearance(a: np.ndarray, b: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """Exact minimum signed clearance of each segment a[i] -> b[i] to the boxes.

    Args:
        a: (N, 3) segment starts, m.
        b: (N, 3) segment ends, m.
        boxes: (K, 6) boxes.

    Returns:
        (N,) minimum over the segment and the boxes of the signed distance, m.
    """
    pa, pb = _as_points(a, "a"), _as_points(b, "b")
    if pa.shape != pb.shape:
        raise CollisionError(f"segment ends differ in shape: {pa.shape} and {pb.shape}")
    out = np.full(len(pa), np.inf)
    if not len(boxes):
        return out
    lo, hi = boxes[:, 0::2], boxes[:, 1::2]
    step = max(1, _CHUNK // (8 * len(boxes)))
    for s in range(0, len(pa), step):
        sa = pa[s : s + step, None, :]
        sd = pb[s : s + step, None, :] - sa
        sd = np.where(np.abs(sd) < 1e-12, 0.0, sd)  # sub-picometre moves: treat as none
        dist = _segment_box_outside(sa, sd, lo, hi)
        hit, depth = _segment_box_inside(sa, sd, lo, hi)
        out[s : s + step] = np.where(hit, np.minimum(depth, 0.0), dist).min(axis=1)
    return out


def segments_that_matter(path: np.ndarray, boxes: np.ndarray, level: float) -> np.ndarray:
    """Indices of the segments of the polyline through the (N >= 2, 3) points whose exact
    clearance may be the polyline's least or at most ``level`` (m); the others are neither.

    The signed clearance is 1-Lipschitz, so no point of a segment is closer than its nearer
    endpoint's clearance less half its length, and none is farther than that endpoint: the
    least clearance is at most the least point's, and a segment whose bound lies above both
    that and ``level`` cannot reach either. A flight that hovers beside a block has
    thousands of segments of almost the same clearance; only those under the least point's
    need the exact check."""
    p = _as_points(path, "path")
    pc = np.asarray(points_clearance(p, boxes))
    lower = np.minimum(pc[:-1], pc[1:]) - 0.5 * np.linalg.norm(np.diff(p, axis=0), axis=1)
    return np.nonzero(lower <= max(level, float(pc.min())))[0]


def polyline_clearance(path: np.ndarray, boxes: np.ndarray) -> float:
    """Exact minimum signed clearance of the polyline through the (N, 3) points (the exact
    segment check on the segments that can hold it: ``segments_that_matter``)."""
    p = _as_points(path, "path")
    if len(p) == 1 or not len(boxes):
        return float(points_clearance(p, boxes)[0]) if len(p) == 1 else float("inf")
    keep = segments_that_matter(p, boxes, -np.inf)
    return float(segments_clearance(p[keep], p[keep + 1], boxes).min())
