"""A* on the course's test_maze (10 x 10 x 3 m, 0.11 m grid, 0.25 m margin) against peers.

Peers, all on the same occupancy grid, start and goal voxels, in the same run:
* a plain-Python heapq A* (26-connected, metric edges, octile heuristic): the reference;
* scikit-image's ``MCP_Geometric`` (compiled Dijkstra-like minimum-cost path), if installed.

Prints medians of repeated warm runs, the first call in a fresh process (imports excluded),
ratios, and peak memory (RSS growth in a fresh process per method).

    python -m quadlab.experiments.benchmarks.bench_astar [--map PATH] [--repeats N]
"""

from __future__ import annotations

import argparse
import heapq
import itertools
import json
import math
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from quadlab.experiments.benchmarks.timing import median_time

DEFAULT_MAP = Path(__file__).resolve().parents[2].parent / "shared" / "maps" / "test_maze.json"


def heapq_astar(occ: np.ndarray, res: float, s: tuple, g: tuple) -> tuple[float, int]:
    """Plain-Python A*: (cost in m, nodes expanded)."""
    nx, ny, nz = occ.shape
    offs = [o for o in itertools.product((-1, 0, 1), repeat=3) if o != (0, 0, 0)]
    lens = [res * math.sqrt(a * a + b * b + c * c) for a, b, c in offs]
    r2, r3 = res * math.sqrt(2), res * math.sqrt(3)

    def h(p):
        d = sorted((abs(p[0] - g[0]), abs(p[1] - g[1]), abs(p[2] - g[2])))
        return d[0] * r3 + (d[1] - d[0]) * r2 + (d[2] - d[1]) * res

    dist = {s: 0.0}
    closed = set()
    heap = [(h(s), s)]
    expanded = 0
    while heap:
        _, u = heapq.heappop(heap)
        if u in closed:
            continue
        closed.add(u)
        expanded += 1
        if u == g:
            return dist[u], expanded
        du = dist[u]
        for (a, b, c), w in zip(offs, lens, strict=True):
            v = (u[0] + a, u[1] + b, u[2] + c)
            if not (0 <= v[0] < nx and 0 <= v[1] < ny and 0 <= v[2] < nz) or occ[v] or v in closed:
                continue
            nd = du + w
            if nd < dist.get(v, math.inf):
                dist[v] = nd
                heapq.heappush(heap, (nd + h(v), v))
    return math.inf, expanded


def mcp_geometric(occ: np.ndarray, res: float, s: tuple, g: tuple) -> float:
    """scikit-image MCP_Geometric from s to g: cost in m."""
    from skimage.graph import MCP_Geometric

    costs = np.where(occ, np.inf, 1.0)
    m = MCP_Geometric(costs, fully_connected=True)
    cum, _ = m.find_costs([s], [g])
    return float(cum[g]) * res


def _setup(map_path: str):
    from quadlab.maps import OccupancyGrid, load_world
    from quadlab.planners.endpoints import snap_to_grid

    w = load_world(map_path)
    grid = OccupancyGrid.build(w, 0.11, 0.25)
    s = tuple(int(i) for i in snap_to_grid(grid, w.start, "start"))
    g = tuple(int(i) for i in snap_to_grid(grid, w.goal, "goal"))
    return w, grid, s, g


def _one(method: str, map_path: str) -> dict:
    """Run one method once in this (fresh) process: time of the first call and RSS growth."""
    w, grid, s, g = _setup(map_path)
    if method == "quadlab":
        from quadlab.planners import plan  # import excluded from the timing
        from quadlab.planners._search_kernel import best_first_search  # noqa: F401
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t = time.perf_counter()
    if method == "quadlab":
        plan(w)
    elif method == "heapq":
        heapq_astar(grid.occupied, 0.11, s, g)
    else:
        mcp_geometric(grid.occupied, 0.11, s, g)
    first = time.perf_counter() - t
    rss1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return {
        "first_call_s": first,
        "rss_growth_mb": (rss1 - rss0) / 1024,
        "peak_rss_mb": rss1 / 1024,
    }


def _fresh(method: str, map_path: str) -> dict:
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "quadlab.experiments.benchmarks.bench_astar",
            "--one",
            method,
            "--map",
            map_path,
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--map", default=str(DEFAULT_MAP))
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--one", choices=["quadlab", "heapq", "mcp"], help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one:
        print(json.dumps(_one(args.one, args.map)))
        return
    from quadlab.planners import plan
    from quadlab.planners._search_kernel import best_first_search

    w, grid, s, g = _setup(args.map)
    r = plan(w)  # warm
    no_cost = np.zeros((1, 1, 1))
    si, gi = np.array(s), np.array(g)
    _, kcost, kexp = best_first_search(grid.occupied, grid.resolution, si, gi, 1.0, no_cost, 0.0)
    hcost, hexp = heapq_astar(grid.occupied, 0.11, s, g)
    rows = {
        "quadlab plan() (grid + search + checks)": median_time(lambda: plan(w), args.repeats),
        "quadlab search core only": median_time(
            lambda: best_first_search(grid.occupied, grid.resolution, si, gi, 1.0, no_cost, 0.0),
            args.repeats,
        ),
        "plain heapq A*": median_time(
            lambda: heapq_astar(grid.occupied, 0.11, s, g), max(3, args.repeats // 5)
        ),
    }
    try:
        mcost = mcp_geometric(grid.occupied, 0.11, s, g)
        rows["scikit-image MCP_Geometric"] = median_time(
            lambda: mcp_geometric(grid.occupied, 0.11, s, g), args.repeats
        )
    except ImportError:
        mcost = None
    ref = rows["quadlab plan() (grid + search + checks)"]
    print(f"map {args.map}: grid {grid.shape}, start voxel {s}, goal voxel {g}")
    print(
        f"costs: quadlab {kcost:.6f} m ({kexp} expanded), heapq {hcost:.6f} m ({hexp} expanded)"
        + (f", MCP {mcost:.6f} m" if mcost is not None else "")
    )
    print(f"path length {r.length:.4f} m\n")
    print(f"{'method':45s} {'median ms':>10s} {'x quadlab':>10s}")
    for name, t in rows.items():
        print(f"{name:45s} {t * 1e3:10.2f} {t / ref:10.1f}")
    print("\nfresh process per method: first call (imports excluded) and the process's peak RSS:")
    for m in ("quadlab", "heapq", "mcp") if mcost is not None else ("quadlab", "heapq"):
        f = _fresh(m, args.map)
        print(
            f"  {m:10s} first call {f['first_call_s'] * 1e3:8.1f} ms   peak RSS {f['peak_rss_mb']:7.1f} MB"
        )
    print(
        f"\nsearch-core memory: {grid.occupied.size * 17 / 1e6:.1f} MB for {grid.occupied.size} voxels "
        "(g float64, parent int64, closed bool)"
    )


if __name__ == "__main__":
    main()
