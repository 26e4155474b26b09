"""Margin checks with python-fcl: a broad-phase manager over the boxes, spheres for points,
capsules for swept segments.

The rule every check in quadlab follows: a sampled curve keeps a margin ``m`` only if its
samples, no more than ``d`` apart *along the curve*, each have clearance ``>= m + d / 2``
(every point of the curve is then within ``d / 2`` of a sample, and clearance is
1-Lipschitz), or if the segments between them, checked as swept capsules of radius ``m``,
touch no box. A 2 cm wall can therefore never fall between two samples.

fcl quirks handled here: its distance query reports -1 for overlapping objects (we use
collision queries for overlap), a result object must not be reused (a fresh one per query),
and its continuous-collision query is not used at all (it misses collisions).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from quadlab.maps.clearance import _as_points, points_clearance, segments_clearance
from quadlab.maps.errors import CollisionError
from quadlab.maps.world import World


def _rotation_z_to(u: np.ndarray) -> np.ndarray:
    """Rotation matrix taking the z axis onto the unit vector u."""
    z = np.array([0.0, 0.0, 1.0])
    c = float(np.dot(z, u))
    if c < -1.0 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])
    v = np.cross(z, u)
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx / (1.0 + c)


class CollisionChecker:
    """fcl scene of a World's obstacles, for sphere and capsule queries.

    Args:
        world: the World whose distinct obstacle boxes form the scene.
    """

    def __init__(self, world: World) -> None:
        import fcl

        self._fcl = fcl
        self.world = world
        self._boxes = world.obstacles
        self._objects = []
        for b in self._boxes:
            size = b[1::2] - b[0::2]
            centre = 0.5 * (b[1::2] + b[0::2])
            self._objects.append(fcl.CollisionObject(fcl.Box(*size), fcl.Transform(centre)))
        self._manager = fcl.DynamicAABBTreeCollisionManager()
        if self._objects:
            self._manager.registerObjects(self._objects)
        self._manager.setup()

    # -------------------------------------------------------------- primitives
    def _sphere(self, p: np.ndarray, r: float):
        fcl = self._fcl
        return fcl.CollisionObject(fcl.Sphere(float(r)), fcl.Transform(np.asarray(p, float)))

    def _capsule(self, a: np.ndarray, b: np.ndarray, r: float):
        fcl = self._fcl
        d = b - a
        length = float(np.linalg.norm(d))
        if length < 1e-12:
            return self._sphere(a, r)
        rot = _rotation_z_to(d / length)
        return fcl.CollisionObject(fcl.Capsule(float(r), length), fcl.Transform(rot, 0.5 * (a + b)))

    def _collides(self, obj) -> bool:
        if not self._objects:
            return False
        fcl = self._fcl
        data = fcl.CollisionData(request=fcl.CollisionRequest())  # fresh result every query
        self._manager.collide(obj, data, fcl.defaultCollisionCallback)
        return bool(data.result.is_collision)

    def _distance(self, obj) -> float:
        if not self._objects:
            return float("inf")
        fcl = self._fcl
        data = fcl.DistanceData(request=fcl.DistanceRequest())
        self._manager.distance(obj, data, fcl.defaultDistanceCallback)
        return max(float(data.result.min_distance), 0.0)  # fcl reports -1 on overlap

    # -------------------------------------------------------------- queries
    def points_collide(self, points: np.ndarray, radius: float) -> np.ndarray:
        """(N,) bool: whether a sphere of ``radius`` (m) at each point touches a box."""
        p = _as_points(points, "points")
        return np.array([self._collides(self._sphere(x, radius)) for x in p], dtype=bool)

    def segments_collide(self, a: np.ndarray, b: np.ndarray, radius: float) -> np.ndarray:
        """(N,) bool: whether the capsule of ``radius`` (m) swept along a[i] -> b[i] touches a box."""
        pa, pb = _as_points(a, "a"), _as_points(b, "b")
        return np.array(
            [self._collides(self._capsule(x, y, radius)) for x, y in zip(pa, pb, strict=True)],
            dtype=bool,
        )

    def points_distance(self, points: np.ndarray) -> np.ndarray:
        """(N,) fcl distance (m) from each point to the nearest box; 0 where inside one."""
        p = _as_points(points, "points")
        return np.array([self._distance(self._sphere(x, 0.0)) for x in p])

    def segments_distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """(N,) fcl distance (m) from each segment a[i] -> b[i] to the nearest box; 0 on contact."""
        pa, pb = _as_points(a, "a"), _as_points(b, "b")
        return np.array(
            [self._distance(self._capsule(x, y, 0.0)) for x, y in zip(pa, pb, strict=True)]
        )


@dataclass(frozen=True)
class MarginCheck:
    """Outcome of a margin check.

    Attributes:
        ok: True when the whole path or sampled curve keeps the margin.
        margin: the margin checked, m.
        min_clearance: exact minimum clearance of the samples or segments, m.
        method: ``"capsules"`` or ``"samples"``.
        spacing: for ``"samples"``, the bound d on the curve length between samples, m.
        first_violation: index of the first failing segment or sample, or None.
        outside_bounds: for ``"samples"``, how many samples lie outside the world's bounds.
    """

    ok: bool
    margin: float
    min_clearance: float
    method: str
    spacing: float = 0.0
    first_violation: int | None = None
    outside_bounds: int = 0


def _check_margin(margin: float) -> float:
    if not (np.isfinite(margin) and margin >= 0):
        raise CollisionError(f"margin must be a finite number >= 0 m, got {margin}")
    return float(margin)


def straight_run_vertices(path: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """Indices of the vertices of the (N, 3) polyline kept when straight runs are merged.

    An interior vertex is dropped only when the segments before and after it point in the
    same direction (unit vectors within ``tol``), so the polyline through the kept vertices
    covers exactly the same points. Zero-length segments are dropped too.
    """
    n = len(path)
    if n < 3:
        return np.arange(n)
    d = np.diff(path, axis=0)
    length = np.linalg.norm(d, axis=1)
    live = np.nonzero(length > 0)[0]  # segments of positive length
    if len(live) == 0:
        return np.array([0, n - 1])
    u = d[live] / length[live, None]
    turn = np.linalg.norm(u[1:] - u[:-1], axis=1) > tol
    inner = live[1:][turn]  # a kept vertex starts each segment after a turn
    return np.concatenate([[0], inner, [n - 1]])


def check_path(
    world: World, path: np.ndarray, margin: float, checker: CollisionChecker | None = None
) -> MarginCheck:
    """Check a polyline by swept capsules of radius ``margin`` (m) with fcl.

    Args:
        world: the World.
        path: (N, 3) polyline vertices, m.
        margin: required clearance, m.
        checker: a CollisionChecker of ``world`` to reuse (built when None).
    """
    margin = _check_margin(margin)
    full = _as_points(path, "path")
    keep = straight_run_vertices(full)
    p = full[keep]
    checker = checker or CollisionChecker(world)
    a, b = (p[:-1], p[1:]) if len(p) > 1 else (p, p)
    hits = checker.segments_collide(a, b, margin)
    clr = segments_clearance(a, b, world.obstacles)
    # fcl decides; the exact clearance is reported (and a numerically borderline touch is
    # also refused when the exact value says so).
    bad = hits | (clr < margin)
    first = int(keep[int(np.argmax(bad))]) if bad.any() else None  # index of the original segment
    return MarginCheck(bool(not bad.any()), margin, float(clr.min()), "capsules", 0.0, first)


def check_samples(
    world: World,
    points: np.ndarray,
    margin: float,
    spacing: float | None = None,
    checker: CollisionChecker | None = None,
) -> MarginCheck:
    """Check a sampled curve: every sample needs clearance >= margin + spacing / 2 and must
    lie within the world's bounds (so the curve stays within spacing / 2 of them).

    Args:
        world: the World.
        points: (N, 3) samples in curve order, m.
        margin: required clearance, m.
        spacing: bound d on the curve length between consecutive samples (m). For a
            trajectory sampled every dt use ``max speed * dt``; when None the largest
            chord between consecutive samples is used (right for straight pieces only).
        checker: a CollisionChecker of ``world`` to reuse.
    """
    margin = _check_margin(margin)
    p = _as_points(points, "points")
    chord = float(np.linalg.norm(np.diff(p, axis=0), axis=1).max()) if len(p) > 1 else 0.0
    d = chord if spacing is None else float(spacing)
    if not np.isfinite(d) or d < chord - 1e-12:
        raise CollisionError(
            f"spacing {d} m is smaller than the largest gap between samples ({chord:.4g} m)"
        )
    checker = checker or CollisionChecker(world)
    need = margin + d / 2
    hits = checker.points_collide(p, need)
    clr = np.asarray(points_clearance(p, world.obstacles))
    outside = ~np.asarray(world.contains(p))
    bad = hits | (clr < need) | outside
    first = int(np.argmax(bad)) if bad.any() else None
    return MarginCheck(
        bool(not bad.any()), margin, float(clr.min()), "samples", d, first, int(outside.sum())
    )
