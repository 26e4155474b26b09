"""The default pipeline over many maps, against a checked-in baseline of flight times.

Default pipeline: A* on the 0.11 m grid, the map's own margin if its file carries one
(course maps do) else 0.25 m, the flight-ready trajectory certified across the report
controller's scenario set (``experiments.flight_ready``; SETUPS), flown by the SE(3)
controller with the same margin as the robot radius. A map regresses when it fails where
the baseline succeeded, flies more than TOLERANCE slower, or keeps more than
CLEARANCE_TOLERANCE m less clearance than the baseline's flight did. Keys
``lab_maze_seed<N>`` are the generated mazes ``maps.generate.lab_maze(N)``.

    python -m quadlab.experiments.regression --update tests/regression/baseline.json [MAPS...]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from quadlab.control import simulate
from quadlab.control.scenarios import ScenarioSpec
from quadlab.experiments.flight_ready import flight_ready_trajectory
from quadlab.experiments.pipeline import loop_limits
from quadlab.maps import World, load_world
from quadlab.maps.errors import QuadlabError
from quadlab.maps.generate import lab_maze

SETUPS = ("report",)
"""The scenario set's controllers (the direct loop's, compiled: 12 flights a round)."""
TOLERANCE = 0.05
CLEARANCE_TOLERANCE = 0.02
"""m: a flight may keep this much less clearance than its baseline (losing 2 cm means the
trajectory, its budget or the controller changed)."""


BASELINE_KEYS = ("success", "flight_time", "min_clearance", "margin", "reason")
"""What the baseline keeps of a row (the rest, duration and path length, is checked against
independent figures in the tests)."""


def regression_world(source: str) -> World:
    """The World of a baseline key: ``lab_maze_seed<N>`` is ``maps.generate.lab_maze(N)``,
    anything else a bundled name or a file (``load_world``)."""
    prefix = "lab_maze_seed"
    if source.startswith(prefix) and source[len(prefix) :].isdigit():
        return lab_maze(int(source[len(prefix) :]))
    return load_world(source)


def fly_default(source: str) -> dict[str, Any]:
    """Run the default pipeline on one map: {success, flight_time (s), min_clearance (m),
    margin (m), reason, duration (s, of the trajectory), path_length (m, of the plan)}."""
    w = regression_world(source)
    margin = w.margin if w.margin is not None else 0.25
    try:
        # the flight-ready loop itself: make_trajectory's summary would also solve the
        # point-mass limit (up to 1.1 s a map), which the baseline does not record
        ready = flight_ready_trajectory(w, margin, loop_limits(SETUPS), ScenarioSpec(setups=SETUPS))
        traj = ready.solution.trajectory
        log = simulate(traj, w, robot_radius=margin)
    except QuadlabError as exc:
        return {
            "success": False,
            "flight_time": None,
            "min_clearance": None,
            "margin": margin,
            "reason": str(exc).splitlines()[0],
            "duration": None,
            "path_length": None,
        }
    s = log.summary()
    clear = s["min_clearance"] if s["min_clearance"] != float("inf") else None  # no obstacles
    return {
        "success": bool(s["success"]),
        "flight_time": s["flight_time"] if s["success"] else None,
        "min_clearance": clear,
        "margin": margin,
        "reason": None if s["success"] else s["status"],
        "duration": traj.duration,
        "path_length": ready.plan.length,
    }


def compare_to_baseline(name: str, got: dict[str, Any], base: dict[str, Any]) -> str | None:
    """None when ``got`` is no worse than ``base``, else a one-line reason."""
    if base["success"] and not got["success"]:
        return f"{name}: succeeded in the baseline, now fails ({got['reason']})"
    if base["success"] and got["flight_time"] > base["flight_time"] * (1 + TOLERANCE):
        return f"{name}: flight time {got['flight_time']:.3f} s is more than {TOLERANCE:.0%} over the baseline {base['flight_time']:.3f} s"
    if (
        base["success"]
        and base.get("min_clearance") is not None
        and got["min_clearance"] is not None
        and got["min_clearance"] < base["min_clearance"] - CLEARANCE_TOLERANCE
    ):
        return (
            f"{name}: flown clearance {got['min_clearance']:.3f} m is more than "
            f"{CLEARANCE_TOLERANCE * 100:.0f} cm below the baseline's {base['min_clearance']:.3f} m"
        )
    return None


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("maps", nargs="+")
    ap.add_argument("--update", required=True, help="baseline JSON to (re)write")
    args = ap.parse_args(argv)
    path = Path(args.update)
    doc = json.loads(path.read_text()) if path.exists() else {}
    for m in args.maps:
        key = Path(m).name if m.endswith(".json") else m  # lab_maze_seed<N> as it is
        doc[key] = {k: v for k, v in fly_default(m).items() if k in BASELINE_KEYS}
        print(key, doc[key])
    path.write_text(json.dumps(dict(sorted(doc.items())), indent=1) + "\n")


if __name__ == "__main__":
    main()
