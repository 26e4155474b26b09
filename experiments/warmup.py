"""Compiling quadlab's kernels ahead of the first real job, and saying so.

The numba kernels (clearance, grid search, closed-form QP and its input scan, the corridor
penalty, the simulation loop, the firmware loops' tick where the bindings are installed) are
compiled on their first call after installation and cached beside their modules; later processes
load them in well under a second. A first ``quadlab compare`` would otherwise sit silently
for about 30-40 s on its first row (and each worker process would compile them again).
"""

from __future__ import annotations

import importlib.util
import sys
import time
from pathlib import Path
from typing import TextIO

KERNELS = {
    "quadlab.maps._clearance_kernel": "points_clearance_kernel",
    "quadlab.planners._search_kernel": "best_first_search",
    "quadlab.trajopt.qp._closed_form_kernel": "_r4",
    "quadlab.trajopt.qp._problem_kernel": "first_fault",
    "quadlab.control._kernels": "simulate_loop",
    "quadlab.trajopt._trajectory_kernel": "flat_rows_kernel",
    "quadlab.trajopt.spatiotemporal._penalty_kernel": "corridor_penalty",
    "quadlab.trajopt.spatiotemporal._minco_kernel": "gbtrf",
    "quadlab.trajopt.spatiotemporal._lbfgs_kernel": "minimise",
}
"""Kernel modules and one function of each whose cache index marks it compiled."""
FIRMWARE_KERNELS = {"quadlab.control._firmware_kernel": "fly_ticks"}
"""The compiled firmware tick's, checked and compiled where the firmware bindings are
installed (about 6 s to compile)."""


def kernels_cached() -> bool:
    """Whether numba's cache holds every module's kernels (index files beside them)."""
    from quadlab.control.firmware import firmware_available

    kernels = {**KERNELS, **(FIRMWARE_KERNELS if firmware_available() else {})}
    for module, function in kernels.items():
        spec = importlib.util.find_spec(module)
        if spec is None or spec.origin is None:
            return False
        origin = Path(spec.origin)
        folder = origin.parent / "__pycache__"
        if not any(folder.glob(f"{origin.stem}.{function}-*.nbi")):
            return False
    return True


def warm_up(out: TextIO = sys.stderr) -> float:
    """Compile the kernels now if they are not cached, with a line on ``out`` before and
    after; returns the seconds it took (0 when they were cached)."""
    if kernels_cached():
        return 0.0
    print(
        "quadlab: compiling its kernels (first run after installation, about 30 s; cached "
        "for later runs)...",
        file=out,
        flush=True,
    )
    t0 = time.perf_counter()
    from quadlab.control import Disturbances, simulate
    from quadlab.experiments.pipeline import make_trajectory
    from quadlab.maps import load_world
    from quadlab.trajopt.spatiotemporal import CorridorProblem, solve_corridor

    world = load_world("empty_room")
    res = make_trajectory(world, "min-snap", optimize_time=True)
    simulate(res.trajectory, world)
    simulate(res.trajectory, world, disturbances=Disturbances(gust_std=0.1))
    box = CorridorProblem([[0.0, 2.0, 0.0, 2.0, 0.0, 2.0]], [0.5, 1.0, 1.0], [1.5, 1.0, 1.0])
    for method in ("lbfgsb", "compiled"):
        solve_corridor(box, method=method)
    from quadlab.control.firmware import firmware_available

    if firmware_available():  # the firmware loops' compiled tick, onboard and offboard
        from quadlab.control.flight_setup import FlightSetup
        from quadlab.control.loops import fly

        for setup in (FlightSetup("onboard", "mellinger"), FlightSetup("offboard", "report")):
            fly(res.trajectory, world, setup, t_final=0.05)
    took = time.perf_counter() - t0
    print(f"quadlab: kernels compiled in {took:.0f} s", file=out, flush=True)
    return took
