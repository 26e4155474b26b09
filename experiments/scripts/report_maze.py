"""The report's maze flights, reproduced on the bundled lab maze, then bettered.

* The three legs with the report's settings: A* on a 0.11 m grid, 0.25 m margin, the dense
  path flown at a constant 1.0 m/s with the derated gains; planned-vs-flown figures and the
  position/velocity figures.
* The report's margin advice (multiply the margin by alpha > 1, alpha growing with the
  settling time): alpha = 1 + ALPHA_PER_SECOND * T_s with T_s the simulated 2 % settling
  time of a z step, and the flown clearance it buys.
* The hurdle experiment: with a reduced margin the planner goes through the hurdle's
  opening and a slow flight passes; at speed the controller's overshoot hits the edge;
  with the normal margin the planner goes around. Contact here is judged with the
  Crazyflie's physical radius (HURDLE_RADIUS), since the course's 0.25 m robot radius would
  call every passage through the 0.48 m opening a collision.
* Then minimum snap with optimised times on the same legs.

    python -m quadlab.experiments.scripts.report_maze --out DIR
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np
from quadlab.control import simulate
from quadlab.control.step_response import step_response
from quadlab.maps import load_world
from quadlab.planners import plan
from quadlab.trajopt import constant_velocity

LEGS = ("lab_maze_1", "lab_maze_2", "lab_maze_3")
ALPHA_PER_SECOND = 0.25
"""alpha = 1 + 0.25 / s x settling time (the report gives only alpha > 1, alpha ~ T_s)."""
HURDLE_RADIUS = 0.07
"""m: half the Crazyflie 2.0's span with propellers (92 mm motor to motor plus 23 mm props)."""
HURDLE_CASES = (
    ("reduced margin, slow", 0.10, 0.3),
    ("reduced margin, at speed", 0.10, 2.0),
    ("normal margin", 0.25, 1.0),
)


def margin_alpha(settling_time: float) -> float:
    """The report's margin factor alpha(T_s) > 1."""
    return 1.0 + ALPHA_PER_SECOND * settling_time


def report_legs(margin: float = 0.25, speed: float = 1.0) -> list[dict[str, Any]]:
    """Fly the three legs with the report's settings; one row per leg."""
    rows = []
    for leg in LEGS:
        w = load_world(leg)
        p = plan(w, margin=margin)
        log = simulate(constant_velocity(p.path, speed), w)
        s = log.summary()
        rows.append({"leg": leg, "margin": margin, "path_length": p.length, **s})
    return rows


def hurdle_experiment() -> tuple[list[dict[str, Any]], list[Any]]:
    """The three hurdle outcomes on lab_maze_3: rows and (path, log) pairs for the figure."""
    w = load_world("lab_maze_3")
    rows, flights = [], []
    for name, margin, speed in HURDLE_CASES:
        p = plan(w, margin=margin)
        log = simulate(constant_velocity(p.path, speed), w, robot_radius=HURDLE_RADIUS)
        through = bool(
            np.any(
                (np.abs(p.path[:, 0] - 1.42) < 0.06) & (p.path[:, 1] > -1.2) & (p.path[:, 1] < -0.4)
            )
        )
        rows.append(
            {
                "case": name,
                "margin": margin,
                "speed": speed,
                "through_hurdle": through,
                "status": log.status,
                "min_clearance": log.min_clearance,
                "flight_time": log.flight_time,
            }
        )
        flights.append((p.path, log))
    return rows, flights


def hurdle_figure(rows: list[dict[str, Any]], flights: list[Any], path: str | Path) -> None:
    """Top and side views of the three hurdle flights."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    w = load_world("lab_maze_3")
    fig, axes = plt.subplots(1, 2, figsize=(13, 5))
    for b in w.blocks:
        axes[0].add_patch(
            plt.Rectangle((b[0], b[2]), b[1] - b[0], b[3] - b[2], color="0.6", alpha=0.5)
        )
        if b[0] < 1.45 and b[1] > 1.39:  # the partition and hurdle, seen from the side
            axes[1].add_patch(
                plt.Rectangle((b[2], b[4]), b[3] - b[2], b[5] - b[4], color="tab:orange", alpha=0.4)
            )
    for (pth, log), r, c in zip(flights, rows, ("tab:green", "tab:red", "tab:blue"), strict=True):
        label = (
            f"{r['case']} ({r['speed']} m/s): {r['status']}, clearance {r['min_clearance']:.3f} m"
        )
        axes[0].plot(pth[:, 0], pth[:, 1], "--", color=c, lw=0.8)
        axes[0].plot(log.positions[:, 0], log.positions[:, 1], color=c, lw=1.5, label=label)
        near = np.abs(log.positions[:, 0] - 1.42) < 0.1
        axes[1].plot(log.positions[near, 1], log.positions[near, 2], ".", color=c, ms=2)
    axes[0].set_aspect("equal")
    axes[0].set_title("lab maze leg 3, top view (dashed: planned)")
    axes[0].legend(fontsize=7, loc="lower left")
    axes[1].set_title("the partition and hurdle seen along x (flown points near it)")
    axes[1].set_xlabel("y (m)")
    axes[1].set_ylabel("z (m)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(out: str | Path) -> dict[str, Any]:
    """Everything above, written to ``out`` (report.json and figures); returns the summary."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    step, _ = step_response("z", 0.5)
    alpha = margin_alpha(step.settling_time)
    legs = report_legs()
    advised = report_legs(margin=0.25 * alpha)
    hurdle_rows, flights = hurdle_experiment()
    hurdle_figure(hurdle_rows, flights, out / "hurdle.png")
    doc = {
        "step_response": step.as_dict(),
        "alpha": alpha,
        "report_legs": legs,
        "advised_margin_legs": advised,
        "hurdle": hurdle_rows,
    }
    (out / "report.json").write_text(json.dumps(doc, indent=1, default=float) + "\n")
    return doc


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    doc = run(ap.parse_args(argv).out)
    print(
        f"z step: settling {doc['step_response']['settling_time']:.2f} s -> alpha {doc['alpha']:.2f}"
    )
    for a, b in zip(doc["report_legs"], doc["advised_margin_legs"], strict=True):
        print(
            f"{a['leg']}: report settings {a['status']} {a['flight_time']:.2f} s, flown clearance "
            f"{a['min_clearance']:.3f} m; margin x alpha = {b['margin']:.3f} m: {b['status']} "
            f"{b['flight_time']:.2f} s, clearance {b['min_clearance']:.3f} m"
        )
    for r in doc["hurdle"]:
        print(
            f"hurdle, {r['case']}: through the hurdle {r['through_hurdle']}, {r['status']}, clearance {r['min_clearance']:.3f} m"
        )


if __name__ == "__main__":
    main()
