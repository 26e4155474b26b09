"""The default pipeline over many maps, against a checked-in baseline of flight times.

Default pipeline: A* on the 0.11 m grid, the map's own margin if its file carries one
(course maps do) else 0.25 m, collision-safe minimum snap with optimised and scaled times,
flown by the SE(3) controller with the same margin as the robot radius. A map regresses
when it fails where the baseline succeeded, or flies more than TOLERANCE slower.

    python -m quadlab.experiments.regression --update tests/regression/baseline.json [MAPS...]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from quadlab.control import simulate
from quadlab.experiments.pipeline import make_trajectory
from quadlab.maps import load_world
from quadlab.maps.errors import QuadlabError

TOLERANCE = 0.05


def fly_default(source: str) -> dict[str, Any]:
    """Run the default pipeline on one map: {success, flight_time, min_clearance, margin, reason}."""
    w = load_world(source)
    margin = w.margin if w.margin is not None else 0.25
    try:
        res = make_trajectory(w, "min-snap", margin=margin, optimize_time=True)
        log = simulate(res.trajectory, w, robot_radius=margin)
    except QuadlabError as exc:
        return {
            "success": False,
            "flight_time": None,
            "min_clearance": None,
            "margin": margin,
            "reason": str(exc).splitlines()[0],
        }
    s = log.summary()
    clear = s["min_clearance"] if s["min_clearance"] != float("inf") else None  # no obstacles
    return {
        "success": bool(s["success"]),
        "flight_time": s["flight_time"] if s["success"] else None,
        "min_clearance": clear,
        "margin": margin,
        "reason": None if s["success"] else s["status"],
    }


def compare_to_baseline(name: str, got: dict[str, Any], base: dict[str, Any]) -> str | None:
    """None when ``got`` is no worse than ``base``, else a one-line reason."""
    if base["success"] and not got["success"]:
        return f"{name}: succeeded in the baseline, now fails ({got['reason']})"
    if base["success"] and got["flight_time"] > base["flight_time"] * (1 + TOLERANCE):
        return f"{name}: flight time {got['flight_time']:.3f} s is more than {TOLERANCE:.0%} over the baseline {base['flight_time']:.3f} s"
    return None


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("maps", nargs="+")
    ap.add_argument("--update", required=True, help="baseline JSON to (re)write")
    args = ap.parse_args(argv)
    path = Path(args.update)
    doc = json.loads(path.read_text()) if path.exists() else {}
    for m in args.maps:
        key = Path(m).name if m.endswith(".json") else m
        doc[key] = fly_default(m)
        print(key, doc[key])
    path.write_text(json.dumps(dict(sorted(doc.items())), indent=1) + "\n")


if __name__ == "__main__":
    main()
