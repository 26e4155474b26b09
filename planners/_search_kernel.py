"""The one best-first search core behind A* and Dijkstra, compiled with numba (cached).

A* is this core with ``h_weight = 1`` (the 26-connected octile distance, admissible and
consistent); Dijkstra is the same core with ``h_weight = 0``.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def _push(keys, vals, size, key, val):
    i = size
    keys[i] = key
    vals[i] = val
    while i > 0:
        p = (i - 1) >> 1
        if keys[p] <= keys[i]:
            break
        keys[p], keys[i] = keys[i], keys[p]
        vals[p], vals[i] = vals[i], vals[p]
        i = p
    return size + 1


@njit(cache=True, inline="always")
def _pop(keys, vals, size):
    key = keys[0]
    val = vals[0]
    size -= 1
    keys[0] = keys[size]
    vals[0] = vals[size]
    i = 0
    while True:
        left = 2 * i + 1
        if left >= size:
            break
        c = left
        if left + 1 < size and keys[left + 1] < keys[left]:
            c = left + 1
        if keys[i] <= keys[c]:
            break
        keys[c], keys[i] = keys[i], keys[c]
        vals[c], vals[i] = vals[i], vals[c]
        i = c
    return key, val, size


@njit(cache=True, inline="always")
def _octile(di, dj, dk, r, d2, d3):
    # sort the three step counts with their axes: a >= b >= c
    ca = abs(di)
    cb = abs(dj)
    cc = abs(dk)
    ra = r[0]
    rb = r[1]
    rc = r[2]
    if ca < cb:
        ca, cb = cb, ca
        ra, rb = rb, ra
    if cb < cc:
        cb, cc = cc, cb
        rb, rc = rc, rb
    if ca < cb:
        ca, cb = cb, ca
        ra, rb = rb, ra
    return cc * d3 + (cb - cc) * np.sqrt(ra * ra + rb * rb) + (ca - cb) * ra


@njit(cache=True)
def best_first_search(occupied, res, start, goal, h_weight, cell_cost, cost_weight):
    """Shortest 26-connected path between two free voxels.

    Args:
        occupied: (nx, ny, nz) bool grid.
        res: (3,) float64 voxel size, m.
        start, goal: (3,) int64 voxel indices (must be free).
        h_weight: 1.0 for A* (octile heuristic), 0.0 for Dijkstra.
        cell_cost: (nx, ny, nz) float64 per-voxel extra cost density (1/m units of
            ``cost_weight``), or a (1, 1, 1) array when unused.
        cost_weight: weight of ``cell_cost``; edge cost = length * (1 + w * mean cell cost).

    Returns:
        (path (M, 3) int64 indices start..goal or empty, cost, nodes expanded).
    """
    nx, ny, nz = occupied.shape
    # Work on a grid padded by one occupied voxel on every side: no bounds checks.
    px, py, pz = nx + 2, ny + 2, nz + 2
    n = px * py * pz
    occ = np.ones(n, dtype=np.bool_)
    use_cost = cost_weight != 0.0 and cell_cost.shape[0] == nx
    cc = np.zeros(n if use_cost else 1)
    for i in range(nx):
        for j in range(ny):
            base = ((i + 1) * py + (j + 1)) * pz + 1
            for k in range(nz):
                occ[base + k] = occupied[i, j, k]
                if use_cost:
                    cc[base + k] = cell_cost[i, j, k]
    g = np.full(n, np.inf)
    parent = np.full(n, -1, dtype=np.int64)
    closed = np.zeros(n, dtype=np.bool_)
    cap = 4096
    keys = np.empty(cap)
    vals = np.empty(cap, dtype=np.int64)
    offs = np.empty((26, 3), dtype=np.int64)
    delta = np.empty(26, dtype=np.int64)
    lens = np.empty(26)
    m = 0
    for a in range(-1, 2):
        for b in range(-1, 2):
            for c in range(-1, 2):
                if a == 0 and b == 0 and c == 0:
                    continue
                offs[m, 0] = a
                offs[m, 1] = b
                offs[m, 2] = c
                delta[m] = (a * py + b) * pz + c
                lens[m] = np.sqrt((a * res[0]) ** 2 + (b * res[1]) ** 2 + (c * res[2]) ** 2)
                m += 1
    d3 = np.sqrt(res[0] ** 2 + res[1] ** 2 + res[2] ** 2)
    gx = goal[0] + 1
    gy = goal[1] + 1
    gz = goal[2] + 1
    s = ((start[0] + 1) * py + start[1] + 1) * pz + start[2] + 1
    t = (gx * py + gy) * pz + gz
    g[s] = 0.0
    h0 = h_weight * _octile(
        goal[0] - start[0], goal[1] - start[1], goal[2] - start[2], res, 0.0, d3
    )
    size = _push(keys, vals, 0, h0, s)
    expanded = 0
    pyz = py * pz
    while size > 0:
        _, u, size = _pop(keys, vals, size)
        if closed[u]:
            continue
        closed[u] = True
        expanded += 1
        if u == t:
            break
        ui = u // pyz
        uj = (u // pz) % py
        uk = u % pz
        gu = g[u]
        for e in range(26):
            v = u + delta[e]
            if occ[v] or closed[v]:
                continue
            w = lens[e]
            if use_cost:
                w = w * (1.0 + cost_weight * 0.5 * (cc[u] + cc[v]))
            gv = gu + w
            if gv < g[v]:
                g[v] = gv
                parent[v] = u
                h = 0.0
                if h_weight != 0.0:
                    h = h_weight * _octile(
                        gx - ui - offs[e, 0],
                        gy - uj - offs[e, 1],
                        gz - uk - offs[e, 2],
                        res,
                        0.0,
                        d3,
                    )
                if size >= cap:
                    cap *= 2
                    nk = np.empty(cap)
                    nv = np.empty(cap, dtype=np.int64)
                    nk[:size] = keys[:size]
                    nv[:size] = vals[:size]
                    keys = nk
                    vals = nv
                size = _push(keys, vals, size, gv + h, v)
    if not closed[t]:
        return np.empty((0, 3), dtype=np.int64), np.inf, expanded
    count = 1
    v = t
    while v != s:
        v = parent[v]
        count += 1
    path = np.empty((count, 3), dtype=np.int64)
    v = t
    for i in range(count - 1, -1, -1):
        path[i, 0] = v // pyz - 1
        path[i, 1] = (v // pz) % py - 1
        path[i, 2] = v % pz - 1
        if i > 0:
            v = parent[v]
    return path, g[t], expanded
