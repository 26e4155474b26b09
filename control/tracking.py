"""Trackable trajectories: slow a trajectory down where a controller's simulated flight comes
closer to an obstacle than the margin or leaves the world's bounds, until every given
controller keeps the margin inside the bounds.

The flights may be in any of the lab's loops (``control.loops``: the direct loop's
controllers run side by side in threads, the compiled loop releases the GIL; the firmware
loops run one after another).

A geometric controller without angular-rate feedforward (RotorPy's SE3Control) lags the
reference by roughly its attitude and motor time constants (~0.24 s for the Crazyflie with
RotorPy's gains), so it overshoots tight turns by about lag x change of velocity. Slowing the
reference only near those turns keeps the rest of the flight at its limits. Each round flies
the trajectory with every controller (quadlab's simulator, contact radius 0 so the whole
flight is seen), caps the speed factor over ``lookback`` s of reference time before each
point that came closer than the margin or lay outside the bounds (and over everything
before a loss of control), and retimes the same geometry
(``trajopt.retime``). Caps only decrease, so the rounds end; the result is re-checked against
the margin by the sampling rule and against the limits.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from quadlab.control.errors import ControlError
from quadlab.control.flight_setup import FlightSetup, Link
from quadlab.control.loops import fly
from quadlab.maps import MarginCheck, World
from quadlab.trajopt import PiecewisePolynomial
from quadlab.trajopt.limits import DynamicLimits, check_limits, scale_to_limits
from quadlab.trajopt.retime import retime, retime_map
from quadlab.trajopt.verify import verify_trajectory

OFFBOARD_LINK = Link(rate=100.0, latency=0.015)
"""The lab's offboard radio link: the ground controller at 100 Hz, 15 ms from measurement to
arrival (the ``offboard:`` names of ``tracking_controllers`` fly through it)."""


def tracking_controllers(names: tuple[str, ...]) -> dict[str, FlightSetup]:
    """Flight setups by name: "report" (quadlab's controller, the report's gains) and
    "rotorpy" (RotorPy's SE3Control law, ``rotorpy_default_controller``) in the direct loop;
    ``loop:controller`` for the lab's other loops (``onboard:mellinger``, ``onboard:lee``,
    ``offboard:report`` through OFFBOARD_LINK, ...; ``control.loops.FlightSetup.parse``)."""
    return {n: FlightSetup.parse(n, OFFBOARD_LINK) for n in names}


@dataclass(frozen=True, eq=False)
class TrackedTrajectory:
    """A trajectory every named controller flies keeping the margin.

    Attributes:
        trajectory: the retimed PiecewisePolynomial (the input one if no round was needed).
        margin_check: its margin check (sampling rule).
        flights: controller name -> FlightLog.summary() of its final simulated flight.
        rounds: fly-and-retime rounds; slowdown: duration / input duration.
    """

    trajectory: PiecewisePolynomial
    margin_check: MarginCheck
    flights: dict[str, dict]
    rounds: int
    slowdown: float


def retime_until_tracked(
    trajectory: PiecewisePolynomial,
    world: World,
    controllers: dict[str, FlightSetup],
    margin: float = 0.25,
    *,
    limits: DynamicLimits | None = None,
    lookback: float = 0.5,
    shrink: float = 0.93,
    knot_spacing: float = 0.15,
    max_rounds: int = 60,
    max_duration: float | None = None,
) -> TrackedTrajectory:
    """Slow ``trajectory`` where the ``controllers`` fly closer than ``margin`` (m).

    Args:
        trajectory: a trajectory that itself keeps ``margin`` (e.g. ``safe_min_snap``'s).
        world: the World.
        controllers: name -> FlightSetup (see ``tracking_controllers``).
        margin: clearance every simulated flight must keep, m.
        limits: re-checked on the result (scaled slower if a transition breaks one).
        lookback: s of reference time before a close point whose speed is capped.
        shrink: cap factor per round (< 1).
        knot_spacing: s between the pinned positions of the retimed geometry.
        max_rounds: rounds before giving up.
        max_duration: s; give up once the retimed trajectory is longer (None: no bound).

    Raises:
        ControlError: no retiming within ``max_rounds`` (or ``max_duration``) lets every
            controller keep the margin inside the bounds, or the retimed trajectory no longer
            keeps it by the sampling rule.
    """
    if not controllers:
        raise ControlError("controllers: expected at least one")
    if not 0.0 < shrink < 1.0 or not lookback > 0.0:
        raise ControlError(f"shrink must be in (0, 1) and lookback > 0 s, got {shrink}, {lookback}")
    T = trajectory.duration
    grid = np.linspace(0.0, T, max(2, int(np.ceil(T / 0.01))) + 1)
    speed = np.ones_like(grid)
    traj = trajectory

    # the direct loop's flights of a round run side by side (the compiled loop releases the
    # GIL), the firmware loops' in this thread; contact radius 0: the whole flight is seen,
    # not just its first contact
    pool = ThreadPoolExecutor(max_workers=min(len(controllers), os.cpu_count() or 1))

    def fly_all(traj: PiecewisePolynomial) -> dict:
        futures = {
            n: pool.submit(fly, traj, world, c, robot_radius=0.0)
            for n, c in controllers.items()
            if not c.uses_firmware
        }
        here = {
            n: fly(traj, world, c, robot_radius=0.0)
            for n, c in controllers.items()
            if c.uses_firmware
        }
        return {n: futures[n].result() if n in futures else here[n] for n in controllers}

    with pool:
        for rounds in range(max_rounds + 1):
            logs = fly_all(traj)
            t_new = retime_map(grid, speed)
            cap = np.zeros(grid.shape, dtype=bool)
            for log in logs.values():
                clr = np.asarray(world.clearance(log.positions))
                bad = (clr < margin) | ~np.asarray(world.contains(log.positions))
                tau = np.interp(log.t[bad], t_new, grid)[None, :]
                near = (grid[:, None] >= tau - lookback) & (grid[:, None] <= tau + 0.05)
                cap |= near.any(axis=1)
                if log.status != "completed":  # lost control: slow everything up to then
                    cap |= grid <= np.interp(log.t[-1], t_new, grid) + 0.05
            if not cap.any():
                break
            if rounds == max_rounds or (max_duration is not None and traj.duration > max_duration):
                worst = {n: round(float(g.min_clearance), 3) for n, g in logs.items()}
                raise ControlError(
                    f"no retiming in {rounds} rounds lets every controller keep {margin:g} m inside "
                    f"the bounds (flown clearance {worst}, {traj.duration:.2f} s)"
                )
            speed[cap] *= shrink
            traj = retime(trajectory, grid, speed, knot_spacing)
            if limits is not None and not check_limits(traj, limits).ok:
                # a transition between speeds broke a limit: slow it all to the limits (the
                # next round flies what is returned)
                traj, factor = scale_to_limits(traj, limits)
                speed /= factor
    check = verify_trajectory(world, traj, margin)
    if not check.ok:
        raise ControlError(
            f"the retimed trajectory comes within {check.min_clearance:.3f} m of an obstacle "
            f"(margin {margin:g} m): plan with a larger margin"
        )
    flights = {n: g.summary() for n, g in logs.items()}
    for n, f in flights.items():
        f["left_bounds"] = not bool(np.all(world.contains(logs[n].positions)))
        if not f["success"] or f["min_clearance"] < margin or f["left_bounds"]:
            raise ControlError(
                f"controller {n!r} does not keep {margin:g} m inside the bounds on the retimed "
                f"trajectory (flown clearance {f['min_clearance']:.3f} m, {f['status']}"
                f"{', left the bounds' if f['left_bounds'] else ''})"
            )
    return TrackedTrajectory(traj, check, flights, rounds, traj.duration / T)
