"""The lab's control loops, selected by name, each flown in quadlab's dynamics.

- ``direct``: a quadlab controller (``report`` or ``rotorpy``) commands rotor speeds at
  500 Hz (``simulator.simulate``, compiled).
- ``offboard``: a quadlab controller on the ground computer at ``Link.rate`` (100 Hz) sends
  collective thrust, attitude and body rates over a radio link (``Link.latency``,
  ``Link.drop_rate``) to the firmware's attitude controller (``firmware_controller``,
  Mellinger by default: its manual mode takes thrust, attitude and rate feedforward), which
  drives the motors through the firmware's power distribution at 1 kHz.
- ``onboard``: the trajectory as Crazyflie pieces (at most 31, refit if needed,
  ``trajopt.exports.fit_crazyflie``) in the firmware's own planner, evaluated at 100 Hz as
  the high-level commander does and tracked by a firmware controller (``mellinger``,
  ``lee``, ``brescianini`` or ``pid``) at 1 kHz.

The firmware loops step the plant once per firmware tick (1 ms RK4, motor lag included), the
whole tick compiled (``_firmware_kernel.fly_ticks``: the firmware's own controller and
power distribution called by address; the high-level commander's goals are the planner's,
taken at its rate before the flight, as its evaluation depends on time alone);
measurement latency and noise of ``Disturbances`` apply to the state the controllers see,
wind, gusts, mass and thrust errors to the plant. The firmware's code comes through
``control.firmware`` (cffirmware, an optional extra).
"""

from __future__ import annotations

import time
from typing import Any, Protocol

import numpy as np
from quadlab.control import _firmware_kernel as FK
from quadlab.control.controller import SE3Controller, rotorpy_default_controller
from quadlab.control.disturbances import Disturbances
from quadlab.control.errors import ControlError
from quadlab.control.firmware import (
    FIRMWARE_MAX_THRUST,
    FIRMWARE_RATE,
    HL_COMMANDER_RATE,
    FirmwareController,
    FirmwarePlanner,
)
from quadlab.control.flight_setup import GROUND_CONTROLLERS, FlightSetup
from quadlab.control.simulator import (
    RUNAWAY_SPEED,
    SETTLE_TIME,
    FlightLog,
    finish_flight,
    flight_horizon,
    reference_rows,
    simulate,
)
from quadlab.control.state import State
from quadlab.control.vehicle import CRAZYFLIE, VehicleParams
from quadlab.maps import World


def ground_controller(name: str, vehicle: VehicleParams = CRAZYFLIE) -> SE3Controller:
    """quadlab's controller by name (GROUND_CONTROLLERS)."""
    if name == "report":
        return SE3Controller(vehicle)
    if name == "rotorpy":
        return rotorpy_default_controller(vehicle)
    raise ControlError(f"unknown controller {name!r} (expected one of {GROUND_CONTROLLERS})")


def fly(
    trajectory: Any,
    world: World | None = None,
    setup: FlightSetup | None = None,
    *,
    vehicle: VehicleParams = CRAZYFLIE,
    disturbances: Disturbances | None = None,
    initial_state: State | None = None,
    t_final: float | None = None,
    settle_time: float = SETTLE_TIME,
    robot_radius: float = 0.25,
    plant: Plant | None = None,
    model: VehicleParams | None = None,
    rate: float = 500.0,
) -> FlightLog:
    """Fly ``trajectory`` in the loop of ``setup`` (default: direct, report controller).

    Args: as ``simulator.simulate`` (the direct loop runs it at 500 Hz); the firmware loops
    tick at 1 kHz. ``onboard`` needs a PiecewisePolynomial (it is uploaded as pieces).
    ``plant``: firmware loops only, another simulator's dynamics stepped once a tick
    (``rotorpy_adapter.RotorPyPlant``); default quadlab's compiled dynamics. ``vehicle`` is
    the true vehicle, ``model`` the one the controllers believe (default the same).
    ``rate``: the direct loop's control and physics rate, Hz (the firmware loops tick at
    1 kHz).

    Returns:
        The FlightLog; its ``info`` names the loop, controller and link, and for the
        firmware loops counts ``nan_outputs`` (controller outputs that were not finite and
        were replaced by the previous command) and ``dropped_packets``.
    """
    setup = setup or FlightSetup()
    if setup.loop == "direct":
        if plant is not None:
            raise ControlError("plant: the direct loop flies quadlab's compiled dynamics only")
        log = simulate(
            trajectory,
            world,
            vehicle=vehicle,
            controller=ground_controller(setup.controller, model or vehicle),
            physics_rate=rate,
            control_rate=rate,
            disturbances=disturbances,
            initial_state=initial_state,
            t_final=t_final,
            settle_time=settle_time,
            robot_radius=robot_radius,
        )
        log.info.update(setup.describe())
        return log
    return _fly_firmware(
        trajectory,
        world,
        setup,
        vehicle,
        disturbances or Disturbances(),
        initial_state,
        t_final,
        settle_time,
        robot_radius,
        plant,
        model or vehicle,
    )


class Plant(Protocol):
    """Dynamics a firmware loop steps: ``step(s, thrusts, wind, dt) -> (s, diverged)`` with
    the packed state s (17,), per-rotor thrust commands (4,) N in quadlab's rotor order, the
    wind (3,) m/s and the step dt (s)."""

    def step(
        self, s: np.ndarray, thrusts: np.ndarray, wind: np.ndarray, dt: float
    ) -> tuple[np.ndarray, bool]: ...


def upload_rows(trajectory: Any) -> tuple[np.ndarray, int]:
    """Crazyflie rows of the trajectory to upload (refit to fit the memory when needed) and
    the number of pieces of the original; ``ExportRefused`` when no refit fits."""
    from quadlab.trajopt import PiecewisePolynomial
    from quadlab.trajopt.exports import fit_crazyflie
    from quadlab.trajopt.trajectory_files import crazyflie_rows

    if not isinstance(trajectory, PiecewisePolynomial):
        raise ControlError("the onboard loop flies a PiecewisePolynomial (uploaded as pieces)")
    return crazyflie_rows(fit_crazyflie(trajectory).trajectory), trajectory.num_segments


def _fly_firmware(
    trajectory: Any,
    world: World | None,
    setup: FlightSetup,
    vehicle: VehicleParams,
    dist: Disturbances,
    initial_state: State | None,
    t_final: float | None,
    settle_time: float,
    robot_radius: float,
    plant: Plant | None,
    model: VehicleParams,
) -> FlightLog:
    t0 = time.perf_counter()
    tf = flight_horizon(trajectory, t_final, settle_time, robot_radius)
    dt = 1.0 / FIRMWARE_RATE
    n = int(np.ceil(tf * FIRMWARE_RATE - 1e-9))
    times = np.arange(n + 1) * dt
    refs = reference_rows(trajectory, times)
    if initial_state is None:
        initial_state = State.hover(refs[0, 0:3], vehicle.hover_rotor_speed, refs[0, 15])
    initial_state.check()
    true_vehicle = vehicle.with_changes(mass=vehicle.mass * (1.0 + dist.mass_error))
    p = true_vehicle.vector(np.asarray(dist.thrust_scale, dtype=float))
    winds = dist.wind_series(n, dt)
    noise = dist.noise_series(n, dt)
    meas_delay = round(dist.latency * FIRMWARE_RATE)
    info: dict[str, Any] = {
        **setup.describe(),
        "physics_rate": FIRMWARE_RATE,
        "control_rate": FIRMWARE_RATE,
        "robot_radius": robot_radius,
        "disturbances": dist,
        "vehicle": vehicle.name,
        "plant": "quadlab" if plant is None else type(plant).__name__,
    }

    onboard = setup.loop == "onboard"
    fc = FirmwareController(setup.controller if onboard else setup.firmware_controller, model)
    hl_every = round(FIRMWARE_RATE / HL_COMMANDER_RATE)
    if onboard:
        rows, original = upload_rows(trajectory)
        planner = FirmwarePlanner(rows)
        planner.start(0.0)
        info.update(uploaded_pieces=len(rows), trajectory_pieces=original)
    else:
        ground = ground_controller(setup.controller, model)
        cvec = ground.vector
        send_every = max(1, round(FIRMWARE_RATE / setup.link.rate))
        delay = round(setup.link.latency * FIRMWARE_RATE)
        drops = np.random.default_rng([setup.link.seed, 3]).random(n // send_every + 1)

    states = np.empty((n + 1, 17))
    thrusts = np.zeros((n, 4))
    states[0] = initial_state.pack()
    if onboard:  # the high-level commander's goals at its rate, and no link
        evals, valid = planner.goals(times[:n:hl_every])
        link = (False, np.zeros(1), 1, 0, np.zeros(1), 0.0)
    else:
        evals, valid = np.zeros((1, 16)), np.zeros(1, dtype=bool)
        link = (True, cvec, send_every, delay, drops, setup.link.drop_rate)
    # (the controller's last commands, the last thrusts, non-finite outputs, dropped packets)
    carry = np.zeros(10)
    carry[0:4] = fc.last_output
    queue = FK.empty_queue(n, link[2])
    vbat, cubic, freewheel, full, exact = true_vehicle.motor_stage_args
    tick_args = (
        refs, noise, winds, p, dt, RUNAWAY_SPEED, meas_delay, *fc.kernel_args(),
        vbat, np.array(cubic), freewheel, full, exact, carry, *link, FIRMWARE_MAX_THRUST,
        queue, hl_every, evals, valid,
    )  # fmt: skip
    if plant is None:
        done = FK.fly_ticks(states, thrusts, *tick_args)
    else:
        done = _fly_ticks_with(plant, n, states, thrusts, tick_args)
    diverged = done < n
    fc.nan_outputs = int(carry[8])
    dropped = int(carry[9])
    info["nan_outputs"] = fc.nan_outputs
    if not onboard:
        info["dropped_packets"] = dropped
    cmds = np.sqrt(np.maximum(thrusts[:done], 0.0) / p[5]).clip(p[8], p[9])
    return finish_flight(
        trajectory,
        world,
        times[: done + 1],
        states[: done + 1],
        cmds,
        refs[: done + 1],
        diverged,
        robot_radius,
        tf,
        t0,
        info,
    )


def _fly_ticks_with(
    plant: Plant, n: int, states: np.ndarray, thrusts: np.ndarray, args: tuple
) -> int:
    """``_firmware_kernel.fly_ticks`` with another simulator's dynamics: each tick's control
    compiled (``control_tick``, the same kernel), the plant stepped here. Returns the ticks
    done (the tick after a lost one)."""
    winds, dt = args[2], args[4]
    for k in range(n):
        FK.control_tick(k, states, thrusts, *args)
        s, lost = plant.step(states[k], thrusts[k], winds[k], dt)
        states[k + 1] = s
        if lost:
            return k + 1
    return n
