"""Flight-ready trajectories on seeded lab-like mazes (``maps.generate.lab_maze``): for each
seed the flight-ready trajectory across a scenario set, or the error that says why there is
none; the median duration, the median time the nominal flight of the set's first loop
takes to settle at the goal ("flown", as ``quadlab fly`` counts it), and the ratios of the
duration to the point-mass limit and to the path's time-optimal bound.

    python3 -m quadlab.experiments.scripts.generated_mazes [--seeds 50] [--setups report,rotorpy]
        [--json FILE]

``--setups`` defaults to the lab's loops (``control.scenarios.default_setups``).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from typing import Any


def maze_row(seed: int, setups: tuple[str, ...], margin: float = 0.25) -> dict[str, Any]:
    """One maze's figures: flight-ready or the error, duration (s), point-mass limit (s),
    ratios, rounds and wall times (s)."""
    from quadlab.experiments.pipeline import make_trajectory
    from quadlab.maps import NoSolutionError
    from quadlab.maps.generate import lab_maze
    from quadlab.trajopt import TrajoptError

    world = lab_maze(seed)
    t0 = time.perf_counter()
    try:
        res = make_trajectory(
            world,
            "min-snap",
            margin=margin,
            optimize_time=True,
            trackable_by=setups,
            point_mass=True,
        )
    except (NoSolutionError, TrajoptError) as exc:  # no path, solution or certificate
        return {"seed": seed, "flight_ready": False, "error": str(exc)}
    s = res.summary()
    return {
        "seed": seed,
        "flight_ready": bool(s["flight_ready"]),
        "duration": s["duration"],
        "flown": s["nominal_flight_time"],
        "point_mass_limit": s["point_mass_limit"],
        "duration_over_point_mass": s["duration_over_point_mass"],
        "duration_over_bound": s["duration_over_bound"],
        "worst_clearance": s["worst_clearance"],
        "pieces": s["segments"],
        "rounds": s["rounds"],
        "optimisation_time": s["optimisation_time"],
        "certification_time": s["certification_time"],
        "wall_time": time.perf_counter() - t0,
    }


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Counts and medians over the mazes that are flight-ready."""
    ok = [r for r in rows if r["flight_ready"]]

    def med(key: str) -> float | None:
        vals = [r[key] for r in ok if r[key] is not None]
        return statistics.median(vals) if vals else None

    return {
        "mazes": len(rows),
        "flight_ready": len(ok),
        "errors": {r["seed"]: r["error"] for r in rows if not r["flight_ready"]},
        "median_duration": med("duration"),
        "median_flown": med("flown"),
        "median_duration_over_point_mass": med("duration_over_point_mass"),
        "median_duration_over_bound": med("duration_over_bound"),
        "median_rounds": med("rounds"),
        "median_optimisation_time": med("optimisation_time"),
        "median_certification_time": med("certification_time"),
        "max_pieces": max((r["pieces"] for r in ok), default=None),
    }


def main(argv: list[str] | None = None) -> int:
    """Print one line per maze and the summary (or write both as JSON)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=50)
    ap.add_argument("--first", type=int, default=0)
    ap.add_argument("--setups", default=None, help="default: the lab's loops")
    ap.add_argument("--json", default=None, metavar="FILE")
    args = ap.parse_args(argv)
    from quadlab.control.scenarios import parse_setups

    setups = parse_setups(args.setups)
    rows = []
    for seed in range(args.first, args.first + args.seeds):
        r = maze_row(seed, setups)
        rows.append(r)
        if r["flight_ready"]:
            pm = r["duration_over_point_mass"]
            print(
                f"seed {seed}: {r['duration']:.2f} s, flown {r['flown']:.2f} s ("
                + ("no point-mass limit" if pm is None else f"{pm:.2f}x the point-mass limit")
                + f", {r['duration_over_bound']:.2f}x its path's bound), worst "
                f"{r['worst_clearance']:.3f} m, {r['rounds']} round(s), "
                f"{r['optimisation_time']:.2f} + {r['certification_time']:.2f} s",
                file=sys.stderr,
            )
        else:
            print(f"seed {seed}: {r['error']}", file=sys.stderr)
    doc = {"setups": list(setups), "summary": summarise(rows), "rows": rows}
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(doc, f, indent=1)
    print(json.dumps(doc["summary"], indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
