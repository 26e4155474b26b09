"""Seeded lab-like mazes: the lab's 5.7 x 4.35 x 2 m room with thin walls (some in L
shapes, full height or not), floor boxes, hurdles and window frames, a start and goal over a
metre high and at least 3 m apart with the straight line between them blocked, and a route
that keeps ``ROUTE_CLEARANCE`` from every obstacle, by construction.

Construction: the route is drawn first (start, two waypoints off to one side of the
start-goal line, goal; every point ``WALL_ROOM`` inside the room). A wall across the
midpoint of the start-goal line blocks the straight line; then obstacles are drawn at random
and each is kept only if its exact distance from every route segment is at least
``ROUTE_CLEARANCE`` (``maps.clearance.segments_clearance``) and from the start and goal at
least ``END_CLEARANCE``. So the route, a path with that clearance, exists in every maze.
"""

from __future__ import annotations

import numpy as np
from quadlab.maps.clearance import points_clearance, segments_clearance
from quadlab.maps.errors import MapError
from quadlab.maps.world import World

ROOM = np.array([-2.2, 3.5, -2.25, 2.1, 0.0, 2.0])
"""m: the lab's room [xmin, xmax, ymin, ymax, zmin, zmax] (5.7 x 4.35 x 2 m)."""
ROUTE_CLEARANCE = 0.3
"""m every obstacle keeps from the route."""
END_CLEARANCE = 0.45
"""m every obstacle keeps from the start and the goal."""
WALL_ROOM = 0.45
"""m the route keeps inside the room's walls."""
THICKNESS = 0.02
"""m: the walls' and frames' thickness (the lab's boards and nets)."""


def _segments(route: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return route[:-1], route[1:]


def _keeps_route(box: np.ndarray, route: np.ndarray) -> bool:
    a, b = _segments(route)
    seg = np.asarray(segments_clearance(a, b, box[None, :]))
    ends = np.asarray(points_clearance(route[[0, -1]], box[None, :]))
    return bool(seg.min() >= ROUTE_CLEARANCE and ends.min() >= END_CLEARANCE)


def _clip(box: np.ndarray) -> np.ndarray | None:
    b = box.copy()
    b[0::2] = np.maximum(b[0::2], ROOM[0::2])
    b[1::2] = np.minimum(b[1::2], ROOM[1::2])
    return b if np.all(b[1::2] - b[0::2] > 1e-3) else None


def _wall(centre: np.ndarray, axis: int, length: float, height: float) -> np.ndarray:
    """A thin wall standing on the floor, across ``axis`` (0: spans x, 1: spans y)."""
    b = np.empty(6)
    half = np.array([THICKNESS / 2, THICKNESS / 2])
    half[axis] = length / 2
    b[0:2] = centre[0] - half[0], centre[0] + half[0]
    b[2:4] = centre[1] - half[1], centre[1] + half[1]
    b[4:6] = 0.0, height
    return b


def _candidates(rng: np.random.Generator) -> list[np.ndarray]:
    """One random obstacle (a list of boxes: a wall, an L, a floor box, a hurdle or a window)."""
    lo, hi = ROOM[0::2], ROOM[1::2]
    c = rng.uniform(lo[:2], hi[:2])
    kind = rng.choice(["wall", "L", "floor box", "hurdle", "window"], p=[0.3, 0.2, 0.2, 0.15, 0.15])
    full = rng.random() < 0.5
    height = ROOM[5] if full else float(rng.uniform(0.8, 1.6))
    axis = int(rng.integers(2))
    length = float(rng.uniform(0.6, 2.0))
    if kind == "wall":
        return [_wall(c, axis, length, height)]
    if kind == "L":
        first = _wall(c, axis, length, height)
        other = 1 - axis
        end = np.array([first[1] if axis == 0 else c[0], first[3] if axis == 1 else c[1]])
        if rng.random() < 0.5:
            end[axis] = first[2 * axis]
        length2 = float(rng.uniform(0.5, 1.5))
        sign = 1 if rng.random() < 0.5 else -1
        centre2 = end.copy()
        centre2[other] += sign * length2 / 2
        return [first, _wall(centre2, other, length2, height)]
    if kind == "floor box":
        size = rng.uniform([0.3, 0.3, 0.3], [0.8, 0.8, 0.9])
        return [np.array([c[0], c[0] + size[0], c[1], c[1] + size[1], 0.0, size[2]])]
    # hurdle (a bar on two posts) or window (a frame of four bars), across ``axis``
    width = float(rng.uniform(0.8, 1.6))
    bottom = float(rng.uniform(0.5, 1.0)) if kind == "window" else 0.0
    top = float(rng.uniform(bottom + 0.7, min(bottom + 1.2, ROOM[5])))
    posts = []
    for side in (-1, 1):
        p = c.copy()
        p[axis] += side * width / 2
        posts.append(_wall(p, 1 - axis, THICKNESS, top))
    bar = _wall(c, axis, width, top)
    bar[4] = top - 0.05
    parts = [*posts, bar]
    if kind == "window":
        sill = _wall(c, axis, width, bottom)
        sill[4] = bottom - 0.05 if bottom > 0.05 else 0.0
        parts.append(sill)
    return parts


def _route(rng: np.random.Generator) -> np.ndarray:
    lo = ROOM[0::2] + WALL_ROOM
    hi = ROOM[1::2] - WALL_ROOM
    for _ in range(1000):
        s = rng.uniform(lo, hi)
        g = rng.uniform(lo, hi)
        s[2], g[2] = rng.uniform(1.0, min(1.6, hi[2]), 2)
        d = g[:2] - s[:2]
        if np.linalg.norm(d) < 3.0:
            continue
        n = np.array([-d[1], d[0]]) / np.linalg.norm(d)
        off = (1 if rng.random() < 0.5 else -1) * rng.uniform(0.8, 1.4)
        w1 = s.copy()
        w2 = g.copy()
        w1[:2] = s[:2] + 0.3 * d + off * n
        w2[:2] = s[:2] + 0.7 * d + off * n
        w1[2], w2[2] = rng.uniform(0.6, 1.6, 2)
        route = np.array([s, w1, w2, g])
        if np.all((route >= lo) & (route <= hi)):
            return route
    raise MapError("lab_maze", "seed", "no route fits the room")  # pragma: no cover


def lab_maze(seed: int, obstacles: int = 10) -> World:
    """A lab-like maze (see the module's docstring), the same for the same ``seed``; its
    ``extras["route"]`` is the (4, 3) route it was built around.

    Args:
        seed: integer seed.
        obstacles: random obstacles tried after the blocking wall (each kept only if it
            keeps the route's clearance; a window or hurdle counts as one).

    Raises:
        MapError: a seed or count that is not a non-negative integer.
    """
    if isinstance(seed, bool) or not (isinstance(seed, int | np.integer) and seed >= 0):
        raise MapError("lab_maze", "seed", f"seed must be an integer >= 0, got {seed!r}")
    if not (isinstance(obstacles, int | np.integer) and obstacles >= 0):
        raise MapError("lab_maze", "obstacles", f"expected an integer >= 0, got {obstacles!r}")
    rng = np.random.default_rng([int(seed), 14])
    for _ in range(100):
        route = _route(rng)
        s, g = route[0], route[-1]
        d = (g - s)[:2]
        mid = 0.5 * (s + g)
        # the blocking wall: across the start-goal line at its midpoint, full height, long
        # enough to cross it, short enough to keep the route's clearance
        axis = 1 if abs(d[0]) > abs(d[1]) else 0
        blocks = []
        for length in (3.0, 2.4, 1.8, 1.2, 0.8):
            wall = _clip(_wall(mid[:2], axis, length, ROOM[5]))
            if wall is not None and _keeps_route(wall, route):
                blocks.append(wall)
                break
        if not blocks:
            continue
        for _ in range(obstacles):
            parts = [_clip(b) for b in _candidates(rng)]
            if all(b is not None for b in parts) and all(_keeps_route(b, route) for b in parts):
                blocks += parts
        B = np.array(blocks)
        line = float(np.min(segments_clearance(s[None, :], g[None, :], B)))
        if line < 0:  # the straight line is blocked
            return World(
                ROOM.copy(),
                B,
                start=s,
                goal=g,
                name=f"lab_maze_seed{seed}",
                extras={"route": np.round(route, 6).tolist()},
            )
    raise MapError(
        f"lab_maze: seed {seed} gave no maze with the straight line blocked"
    )  # pragma: no cover
