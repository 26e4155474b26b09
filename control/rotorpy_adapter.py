"""The one place quadlab speaks RotorPy's dicts (states, controls, vehicle parameters).

RotorPy's state dict has keys ``x, v, q ([i, j, k, w]), w, wind, rotor_speeds``; its
controllers return ``{"cmd_motor_speeds": ...}`` from ``update(t, state, flat_output)``;
its vehicles take a ``quad_params`` dict. Trajectories go the other way through
``quadlab.trajopt.flightsim_adapter.FlightsimTrajectory``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from quadlab.control.controller import SE3Controller
from quadlab.control.state import State
from quadlab.control.vehicle import VehicleParams
from quadlab.trajopt import FlatOutputs


def rotorpy_params(vehicle: VehicleParams) -> dict[str, Any]:
    """RotorPy ``quad_params`` for the same vehicle (rotor i at the same body position)."""
    r = vehicle.rotor_positions
    drag = 1.0 if vehicle.drag else 0.0
    return {
        "mass": vehicle.mass,
        "Ixx": vehicle.inertia[0],
        "Iyy": vehicle.inertia[1],
        "Izz": vehicle.inertia[2],
        "Ixy": 0.0,
        "Iyz": 0.0,
        "Ixz": 0.0,
        "num_rotors": 4,
        "rotor_pos": {f"r{i + 1}": r[i] for i in range(4)},
        "rotor_directions": np.asarray(vehicle.rotor_directions, dtype=float),
        "rI": np.zeros(3),
        "c_Dx": vehicle.body_drag[0] * drag,
        "c_Dy": vehicle.body_drag[1] * drag,
        "c_Dz": vehicle.body_drag[2] * drag,
        "k_eta": vehicle.k_thrust,
        "k_m": vehicle.k_moment,
        "k_d": vehicle.rotor_drag[0] * drag,
        "k_z": vehicle.rotor_drag[2] * drag,
        "k_h": 0.0,
        "k_flap": 0.0,
        "tau_m": vehicle.motor_time_constant,
        "rotor_speed_min": vehicle.rotor_speed_min,
        "rotor_speed_max": vehicle.rotor_speed_max,
        "motor_noise_std": 0.0,
        "k_w": 1.0,
        "k_v": 10.0,
        "kp_att": 310.0,
        "kd_att": 57.0,
    }


def state_to_dict(s: State, wind: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """A quadlab State as RotorPy's state dict."""
    return {
        "x": s.x.copy(),
        "v": s.v.copy(),
        "q": s.q.copy(),
        "w": s.w.copy(),
        "wind": np.zeros(3) if wind is None else np.asarray(wind, float),
        "rotor_speeds": s.rotor_speeds.copy(),
    }


def state_from_dict(d: dict[str, Any]) -> State:
    """RotorPy's state dict as a quadlab State."""
    return State(
        *(np.asarray(d[k], dtype=float).copy() for k in ("x", "v", "q", "w", "rotor_speeds"))
    )


def flat_from_dict(d: dict[str, Any]) -> FlatOutputs:
    """RotorPy / flightsim flat-output dict as FlatOutputs."""
    return FlatOutputs(
        *(np.asarray(d[k], float) for k in ("x", "x_dot", "x_ddot", "x_dddot", "x_ddddot")),
        float(d["yaw"]),
        float(d["yaw_dot"]),
    )


class RotorPyController:
    """quadlab's SE3Controller with RotorPy's controller interface, for RotorPy's loop."""

    def __init__(self, controller: SE3Controller) -> None:
        self.controller = controller

    def update(
        self, t: float, state: dict[str, Any], flat_output: dict[str, Any]
    ) -> dict[str, Any]:
        """RotorPy's call: returns {"cmd_motor_speeds", "cmd_thrust", "cmd_moment", ...}."""
        c = self.controller.update(t, state_from_dict(state), flat_from_dict(flat_output))
        return {
            "cmd_motor_speeds": c.rotor_speeds,
            "cmd_thrust": c.thrust,
            "cmd_moment": c.moment,
            "cmd_q": np.array([0.0, 0.0, 0.0, 1.0]),
            "cmd_w": np.zeros(3),
            "cmd_v": np.zeros(3),
            "cmd_acc": np.zeros(3),
            "cmd_motor_thrusts": self.controller.vehicle.k_thrust * c.rotor_speeds**2,
        }


def fly_in_rotorpy(
    trajectory: Any,
    world: Any = None,
    *,
    vehicle: VehicleParams | None = None,
    controller: SE3Controller | None = None,
    sim_rate: float = 500.0,
    t_final: float | None = None,
    safety_margin: float = 0.25,
) -> dict[str, Any]:
    """Fly a quadlab trajectory in RotorPy's own simulator (``rotorpy.environments.Environment``).

    Args:
        trajectory: a quadlab PiecewisePolynomial (wrapped by FlightsimTrajectory).
        world: a quadlab World (handed to RotorPy as its own World) or None.
        vehicle: default the Crazyflie.
        controller: a quadlab SE3Controller to fly in RotorPy's loop, or None for
            RotorPy's own SE3Control with its default gains.
        sim_rate: RotorPy's simulation rate, Hz.
        t_final: default the trajectory's duration plus 3 s.
        safety_margin: RotorPy's collision radius, m.

    Returns:
        RotorPy's result dict (time, state, control, flat, exit, ...).
    """
    import json
    import tempfile

    import matplotlib

    matplotlib.use("Agg")
    from quadlab.control.vehicle import CRAZYFLIE
    from quadlab.trajopt.flightsim_adapter import FlightsimTrajectory
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.environments import Environment
    from rotorpy.vehicles.multirotor import Multirotor
    from rotorpy.world import World as RotorPyWorld

    v = vehicle or CRAZYFLIE
    params = rotorpy_params(v)
    start = trajectory.evaluate(0.0)
    init = state_to_dict(State.hover(start, v.hover_rotor_speed))
    quad = Multirotor(
        params, initial_state=init, control_abstraction="cmd_motor_speeds", aero=v.drag
    )
    ctrl = RotorPyController(controller) if controller is not None else SE3Control(params)
    rworld = None
    if world is not None:
        with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
            json.dump(world.to_dict(), f)
        rworld = RotorPyWorld.from_file(f.name)
    env = Environment(
        vehicle=quad,
        controller=ctrl,
        trajectory=FlightsimTrajectory(trajectory),
        world=rworld,
        sim_rate=sim_rate,
        safety_margin=safety_margin,
    )
    tf = trajectory.duration + 3.0 if t_final is None else t_final
    return env.run(
        t_final=tf, use_mocap=False, terminate=False, plot=False, animate_bool=False, verbose=False
    )


class RotorPyPlant:
    """RotorPy's Multirotor dynamics (its own integrator, motor lag and aerodynamics) as the
    plant of a firmware loop (``control.loops.fly(..., plant=RotorPyPlant(vehicle))``): an
    independent simulator of the same vehicle under the firmware's code.

    Args:
        vehicle: the true vehicle (handed to RotorPy as ``quad_params``).
        runaway_speed: m/s above which the flight counts as lost.
    """

    def __init__(self, vehicle: VehicleParams, runaway_speed: float = 30.0) -> None:
        from rotorpy.vehicles.multirotor import Multirotor

        self.vehicle = vehicle
        self.runaway_speed = runaway_speed
        init = state_to_dict(State.hover(np.zeros(3), vehicle.hover_rotor_speed))
        self._quad = Multirotor(
            rotorpy_params(vehicle),
            initial_state=init,
            control_abstraction="cmd_motor_speeds",
            aero=vehicle.drag,
        )

    def step(
        self, s: np.ndarray, thrusts: np.ndarray, wind: np.ndarray, dt: float
    ) -> tuple[np.ndarray, bool]:
        """One RotorPy step of dt (s) with per-rotor thrust commands (4,) N."""
        speeds = np.sqrt(np.maximum(np.asarray(thrusts, float), 0.0) / self.vehicle.k_thrust)
        state = state_to_dict(State.unpack(s), wind)
        new = self._quad.step(state, {"cmd_motor_speeds": speeds}, dt)
        out = State(*(np.asarray(new[k], float) for k in ("x", "v", "q", "w", "rotor_speeds")))
        packed = out.pack()
        lost = (
            not np.all(np.isfinite(packed))
            or np.linalg.norm(out.v) > self.runaway_speed
            or 1 - 2 * (out.q[0] ** 2 + out.q[1] ** 2) < 0.0
        )
        return packed, bool(lost)
