"""``simulate``: fly a trajectory with the SE(3) controller and report what happened.

The physics runs at ``physics_rate`` (RK4), the controller at ``control_rate``; the whole
loop is compiled. Collision is judged afterwards against the world with ``robot_radius``
by the collision layer's exact segment clearance along the flown path (every physics
step's straight piece is checked, so nothing passes between steps), and the log is cut at
the first contact.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from quadlab.control import _kernels as K
from quadlab.control.controller import SE3Controller, flat_row
from quadlab.control.disturbances import Disturbances
from quadlab.control.errors import ControlError
from quadlab.control.state import State
from quadlab.control.vehicle import CRAZYFLIE, VehicleParams
from quadlab.maps import World
from quadlab.maps.clearance import segments_clearance, segments_that_matter

RUNAWAY_SPEED = 30.0
"""m/s: a Crazyflie going faster than this has lost control (status diverged)."""
GOAL_TOLERANCE = 0.1
"""m: flight time is counted until the vehicle stays within this distance of the goal."""
SETTLE_TIME = 3.0
"""s a flight is simulated past its trajectory's end by default (to settle at the goal)."""


@dataclass(frozen=True, eq=False)
class FlightLog:
    """A simulated flight.

    Attributes:
        t: (N,) times, s (one per control period, from 0).
        states: (N, 17) packed states (x, v, q [i,j,k,w], w, rotor speeds).
        commands: (N - 1, 4) rotor-speed commands, rad/s.
        reference: (N, 17) reference rows (position..snap, yaw, yaw rate).
        status: "completed", "collided", "timed_out" or "diverged".
        reached_goal: whether the vehicle ended and stayed within GOAL_TOLERANCE of the goal.
        flight_time: time after which it stays within GOAL_TOLERANCE of the goal, s (nan if never).
        min_clearance: exact minimum clearance of the flown path minus nothing (m), inf
            without a world; contact means min_clearance < robot_radius.
        collision_time: time of first contact, s, or None.
        wall_time: simulation wall time, s.
        info: settings and figures (rates, radius, disturbances).
    """

    t: np.ndarray
    states: np.ndarray
    commands: np.ndarray
    reference: np.ndarray
    status: str
    reached_goal: bool
    flight_time: float
    min_clearance: float
    collision_time: float | None
    wall_time: float
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def positions(self) -> np.ndarray:
        """(N, 3) flown positions, m."""
        return self.states[:, 0:3]

    @property
    def tracking_error(self) -> np.ndarray:
        """(N,) distance between flown and reference positions, m."""
        return np.linalg.norm(self.states[:, 0:3] - self.reference[:, 0:3], axis=1)

    @property
    def flight_distance(self) -> float:
        """Length of the flown path, m."""
        return float(np.linalg.norm(np.diff(self.positions, axis=0), axis=1).sum())

    def summary(self) -> dict[str, Any]:
        """JSON-ready figures."""
        e = self.tracking_error
        return {
            "status": self.status,
            "success": self.status == "completed" and self.reached_goal,
            "reached_goal": self.reached_goal,
            "collided": self.status == "collided",
            "flight_time": self.flight_time,
            "flight_distance": self.flight_distance,
            "min_clearance": self.min_clearance,
            "max_tracking_error": float(e.max()),
            "rms_tracking_error": float(np.sqrt(np.mean(e**2))),
            "sim_wall_time": self.wall_time,
        }


def reference_rows(trajectory: Any, times: np.ndarray) -> np.ndarray:
    """(N, 17) flat-output rows of ``trajectory`` at ``times``.

    Accepts quadlab trajectories (``evaluate(t, order)`` and ``yaw``), any object with
    ``flat_outputs(t)``, or a flightsim/RotorPy trajectory with ``update(t)`` (a dict).
    """
    if hasattr(trajectory, "flat_rows"):  # quadlab's PiecewisePolynomial: one pass
        rows = trajectory.flat_rows(np.asarray(times, dtype=float))
    elif hasattr(trajectory, "evaluate") and hasattr(trajectory, "yaw"):
        rows = np.empty((len(times), 17))
        for k in range(5):
            rows[:, 3 * k : 3 * k + 3] = trajectory.evaluate(times, k)
        rows[:, 15] = trajectory.yaw(times)
        rows[:, 16] = trajectory.yaw(times, 1)
    elif hasattr(trajectory, "flat_outputs"):
        rows = np.array([flat_row(trajectory.flat_outputs(float(t))) for t in times])
    elif hasattr(trajectory, "update"):
        keys = ("x", "x_dot", "x_ddot", "x_dddot", "x_ddddot")
        rows = []
        for t in times:
            d = trajectory.update(float(t))
            try:
                rows.append(
                    np.concatenate(
                        [np.asarray(d[k], float) for k in keys] + [[d["yaw"], d["yaw_dot"]]]
                    )
                )
            except KeyError as exc:
                raise ControlError(f"trajectory.update({t}) has no flat output {exc}") from None
        rows = np.array(rows)
    else:
        raise ControlError("trajectory: expected evaluate/yaw, flat_outputs(t) or update(t)")
    if rows.shape != (len(times), 17) or not np.all(np.isfinite(rows)):
        bad = np.argwhere(~np.isfinite(rows))[0] if rows.size else [0]
        raise ControlError(f"trajectory gives no finite flat outputs at t = {times[bad[0]]:.3f} s")
    return rows


def time_at_goal(t: np.ndarray, pos: np.ndarray, goal: np.ndarray) -> float:
    """Time (s) from which the (N, 3) positions at the (N,) times t stay within
    GOAL_TOLERANCE of ``goal`` (3,): the flight time of a completed flight (nan if the last
    position is farther, 0 if none is)."""
    far = np.linalg.norm(pos - goal, axis=1) > GOAL_TOLERANCE
    if far[-1]:
        return float("nan")
    idx = np.nonzero(far)[0]
    return float(t[idx[-1] + 1]) if len(idx) else 0.0


def _first_contact(world: World, pos: np.ndarray, radius: float) -> tuple[float, int | None]:
    """(exact min clearance of the flown polyline, index of the first segment within radius)."""
    boxes = world.obstacles
    if len(boxes) == 0 or len(pos) < 2:
        below = np.nonzero(pos[:, 2] < world.lower[2])[0]
        return float("inf"), (int(below[0]) if len(below) else None)
    # the exact value only where it can be the least or under the radius
    cand = segments_that_matter(pos, boxes, radius)
    exact = np.full(len(pos) - 1, np.inf)
    exact[cand] = segments_clearance(pos[cand], pos[cand + 1], boxes)
    hits = np.nonzero(exact < radius)[0]
    below = np.nonzero(pos[:, 2] < world.lower[2])[0]
    first = int(hits[0]) if len(hits) else None
    if len(below) and (first is None or below[0] < first):
        first = int(below[0])
    return float(exact.min()), first


def flight_horizon(
    trajectory: Any, t_final: float | None, settle_time: float, robot_radius: float
) -> float:
    """The simulated horizon, s: ``t_final``, or the trajectory's duration plus
    ``settle_time``; refuses a negative ``robot_radius`` (m) or a horizon that is not a
    positive number."""
    if not (np.isfinite(robot_radius) and robot_radius >= 0):
        raise ControlError(f"robot_radius must be >= 0 m, got {robot_radius}")
    duration = float(getattr(trajectory, "duration", 0.0))
    tf = duration + settle_time if t_final is None else float(t_final)
    if not (np.isfinite(tf) and tf > 0):
        raise ControlError(f"t_final must be a positive number of s, got {tf}")
    return tf


def simulate(
    trajectory: Any,
    world: World | None = None,
    *,
    vehicle: VehicleParams = CRAZYFLIE,
    controller: SE3Controller | None = None,
    disturbances: Disturbances | None = None,
    initial_state: State | None = None,
    physics_rate: float = 500.0,
    control_rate: float = 500.0,
    t_final: float | None = None,
    settle_time: float = SETTLE_TIME,
    robot_radius: float = 0.25,
) -> FlightLog:
    """Fly ``trajectory`` and return the FlightLog.

    Args:
        trajectory: a quadlab trajectory, or any object giving flat outputs (see reference_rows).
        world: obstacles for collision checks (None: free space).
        vehicle: the true vehicle (the controller's model is ``controller.vehicle``).
        controller: default SE3Controller(vehicle) with the report's gains.
        disturbances: wind, gusts, mass error, weak motor, noise, latency.
        initial_state: default at rest at the trajectory's start, rotors at hover speed.
        physics_rate: RK4 steps per second (a multiple of control_rate).
        control_rate: controller updates per second.
        t_final: simulated time, s; default the trajectory's duration plus settle_time.
        robot_radius: collision radius, m (0.25, the course's figure).
    """
    t0 = time.perf_counter()
    dist = disturbances or Disturbances()
    ctrl = controller or SE3Controller(vehicle)
    if not (
        np.isfinite(control_rate)
        and control_rate > 0
        and np.isfinite(physics_rate)
        and physics_rate > 0
    ):
        raise ControlError(
            f"rates must be positive, got physics {physics_rate} Hz, control {control_rate} Hz"
        )
    substeps = round(physics_rate / control_rate)
    if substeps < 1 or abs(substeps * control_rate - physics_rate) > 1e-6 * physics_rate:
        raise ControlError(
            f"physics_rate {physics_rate} must be a multiple of control_rate {control_rate}"
        )
    dt = 1.0 / physics_rate
    fastest = max(
        1.0 / vehicle.motor_time_constant,
        float(ctrl.gains.kw.max()),
        float(np.sqrt(ctrl.gains.kR.max())),
    )
    if dt * fastest > 1.0 or 1.0 / control_rate * float(ctrl.gains.kw.max()) > 1.5:
        raise ControlError(
            f"step size {dt:.4g} s (physics {physics_rate:g} Hz, control {control_rate:g} Hz) is too "
            f"large for dynamics with rates up to {fastest:.0f} 1/s: use 200 Hz or more"
        )
    tf = flight_horizon(trajectory, t_final, settle_time, robot_radius)
    n = int(np.ceil(tf * control_rate - 1e-9))
    times = np.arange(n + 1) / control_rate
    refs = reference_rows(trajectory, times)
    if initial_state is None:
        initial_state = State.hover(refs[0, 0:3], vehicle.hover_rotor_speed, refs[0, 15])
    initial_state.check()
    plant = vehicle.with_changes(mass=vehicle.mass * (1.0 + dist.mass_error))
    p = plant.vector(np.asarray(dist.thrust_scale, dtype=float))
    latency = round(dist.latency * control_rate)
    states, cmds, done, code = K.simulate_loop(
        initial_state.pack(),
        refs[:-1],
        ctrl.vector,
        p,
        dist.wind_series(n, 1.0 / control_rate),
        dist.noise_series(n, 1.0 / control_rate),
        latency,
        dt,
        substeps,
        RUNAWAY_SPEED,
    )
    return finish_flight(
        trajectory,
        world,
        times[: done + 1],
        states,
        cmds,
        refs[: done + 1],
        code == K.STATUS_DIVERGED,
        robot_radius,
        tf,
        t0,
        {
            "physics_rate": physics_rate,
            "control_rate": control_rate,
            "robot_radius": robot_radius,
            "disturbances": dist,
            "vehicle": vehicle.name,
        },
    )


def finish_flight(
    trajectory: Any,
    world: World | None,
    t: np.ndarray,
    states: np.ndarray,
    cmds: np.ndarray,
    refs: np.ndarray,
    diverged: bool,
    robot_radius: float,
    t_final: float,
    wall_start: float,
    info: dict[str, Any],
) -> FlightLog:
    """The FlightLog of a flown loop (any loop: direct, offboard, onboard): contact against
    ``world`` at ``robot_radius`` (log cut after the first), status and flight time.

    Args:
        t: (N,) times, s; states: (N, 17); cmds: (N - 1, 4) rotor-speed commands, rad/s;
        refs: (N, 17) reference rows; diverged: the loop lost control at its end;
        t_final: the simulated horizon, s (the goal is the reference there);
        wall_start: ``time.perf_counter()`` when the flight began.
    """
    status = "diverged" if diverged else "completed"
    min_clear, contact, collision_time = float("inf"), None, None
    if world is not None:
        min_clear, contact = _first_contact(world, states[:, 0:3], robot_radius)
        if contact is not None:
            status = "collided"
            collision_time = float(t[contact + 1]) if contact + 1 < len(t) else float(t[-1])
            keep = contact + 2
            t, states, refs, cmds = t[:keep], states[:keep], refs[:keep], cmds[: keep - 1]
    # a flight that collided or lost control never reached the goal (its last reference
    # point is not the goal)
    ftime = float("nan")
    if status == "completed":
        goal = reference_rows(trajectory, np.array([t_final]))[0, 0:3]
        ftime = time_at_goal(t, states[:, 0:3], goal)
    reached = status == "completed" and not np.isnan(ftime)
    if status == "completed" and not reached:
        status = "timed_out"
    return FlightLog(
        t,
        states,
        cmds,
        refs,
        status,
        bool(reached),
        ftime,
        min_clear,
        collision_time,
        time.perf_counter() - wall_start,
        info,
    )
