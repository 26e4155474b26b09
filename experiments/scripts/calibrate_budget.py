"""Calibrate the tracking budget of each controller (``control.budgets.CALIBRATED``).

Data: on each calibration map (the bundled lab-like maps), the corridor optimiser's
trajectory with no budget at each of THRUST_SCALES of the aggressive thrust (fast to gentle), flown across the scenario set; for every piece i and setup, the most its
scenarios' flights missed the margin or the room by (``Certificate.piece_shortfall``: over
the flown samples whose nearest reference point lies on piece i; 0 where they kept both)
against J_i and A_i, the bounds on |jerk| and |acceleration| over piece i and the one
before it. With no budget the trajectory touches its corridor's faces, which keep exactly
the margin from the obstacles, so the shortfall is the clearance the flights lose there:
the budget a trajectory must keep from the faces for them to keep the margin.

Fit: per setup the linear program

    minimise sum_i (floor + jerk_gain J_i + accel_gain A_i)
    subject to floor + jerk_gain J_i + accel_gain A_i >= observed_i,  all gains >= 0,

the least upper envelope of the data: on every calibration piece the budget covers the
clearance its setup's flights lost. The certify-and-tighten loop covers what it misses
elsewhere; the held-out maps (the shared maps, generated mazes) test it.

``python3 -m quadlab.experiments.scripts.calibrate_budget [--jobs N]`` prints the fitted budgets
and each setup's worst ratio of observed error to prediction.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace

import numpy as np

CALIBRATION_MAPS = ("lab_maze_1", "lab_maze_2", "lab_maze_3", "window_wall", "slalom")
THRUST_SCALES = (1.0, 0.9, 0.8)
"""Of the aggressive limits' thrust fraction (against the firmware's ceiling when a firmware
loop is in the set): 12.8, 11.5 and 10.2 m/s^2 with the firmware, from fast to gentle."""


def piece_features(jerk: np.ndarray, accel: np.ndarray) -> np.ndarray:
    """(S, 3) [1, J_i, A_i] with J_i, A_i the largest of piece i's and piece i-1's bounds
    (the budget's lag: ``TrackingBudget``)."""
    J = np.maximum(jerk, np.concatenate([[0.0], jerk[:-1]]))
    A = np.maximum(accel, np.concatenate([[0.0], accel[:-1]]))
    return np.column_stack([np.ones_like(J), J, A])


def fit_envelope(features: np.ndarray, observed: np.ndarray) -> np.ndarray:
    """(3,) [floor, jerk_gain, accel_gain] >= 0 of the least upper envelope (the module's
    linear program) of ``observed`` (N,) over ``features`` (N, 3)."""
    from scipy.optimize import linprog

    res = linprog(
        features.sum(axis=0),
        A_ub=-features,
        b_ub=-observed,
        bounds=[(0, None)] * 3,
        method="highs",
    )
    if not res.success:
        raise RuntimeError(f"the budget fit failed: {res.message}")
    return res.x


def collect(jobs: int = 2) -> dict[str, list[tuple[np.ndarray, np.ndarray]]]:
    """setup -> [(features (S, 3), observed (S,))] over the calibration maps and speeds."""
    from quadlab.control.scenarios import ScenarioSpec, certify, lab_loops
    from quadlab.experiments.flight_ready import corridor_for
    from quadlab.experiments.pipeline import AGGRESSIVE_LIMITS, loop_limits
    from quadlab.maps import load_world
    from quadlab.trajopt.spatiotemporal import CorridorProblem, solve_corridor

    # every setup with a calibrated budget: the lab's loops and RotorPy's SE3Control
    spec = ScenarioSpec(setups=("report", "rotorpy", *lab_loops()))
    base = loop_limits(spec.setups, AGGRESSIVE_LIMITS)
    data: dict[str, list] = {s: [] for s in spec.setups}
    for name in CALIBRATION_MAPS:
        world = load_world(name)
        _, joins, boxes = corridor_for(world, 0.25)
        for frac in THRUST_SCALES:
            lim = replace(base, thrust_fraction=base.thrust_fraction * frac)
            sol = solve_corridor(CorridorProblem(boxes, world.start, world.goal, lim), joins=joins)
            cert = certify(sol.trajectory, world, spec, 0.25, processes=jobs)
            f = piece_features(sol.jerk_bound, sol.accel_bound)
            for s in spec.setups:
                data[s].append((f, np.maximum(cert.piece_shortfall(sol.trajectory, s), 0.0)))
            print(
                f"{name} {frac:.0%}: {sol.trajectory.duration:.2f} s, "
                + ", ".join(
                    f"{s} {cert.piece_shortfall(sol.trajectory, s).max():+.3f}" for s in spec.setups
                ),
                file=sys.stderr,
            )
    return data


def main(argv: list[str] | None = None) -> int:
    """Print the fitted budget of every setup."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args(argv)
    for setup, rows in collect(args.jobs).items():
        F = np.vstack([f for f, _ in rows])
        obs = np.concatenate([o for _, o in rows])
        gains = fit_envelope(F, obs)
        pred = F @ gains
        print(
            f"{setup}: floor {gains[0]:.4f} m, jerk_gain {gains[1]:.3e} s^3, "
            f"accel_gain {gains[2]:.3e} s^2; {len(obs)} pieces ({np.count_nonzero(obs)} fell "
            f"short), median shortfall/prediction where short "
            f"{np.median(obs[obs > 0] / pred[obs > 0]) if np.any(obs > 0) else 0:.2f}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
