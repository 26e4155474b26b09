"""Rigid-body quadrotor dynamics (unit quaternion, first-order motors, saturation, drag)."""

from __future__ import annotations

import numpy as np
from quadlab.control import _kernels as K
from quadlab.control.errors import ControlError
from quadlab.control.state import State
from quadlab.control.vehicle import CRAZYFLIE, VehicleParams


class Quadrotor:
    """A simulated vehicle: ``step`` integrates with RK4 under held rotor-speed commands.

    Rotor-speed commands are clipped to the vehicle's limits (no negative thrust, no
    speed past the maximum); rotors follow them with the motor time constant.

    Args:
        vehicle: VehicleParams.
        thrust_scale: (4,) per-rotor thrust factor (1 = nominal; 0.8 = a weak motor).
    """

    def __init__(
        self, vehicle: VehicleParams = CRAZYFLIE, thrust_scale: np.ndarray | None = None
    ) -> None:
        self.vehicle = vehicle
        self._p = vehicle.vector(thrust_scale)

    @property
    def vector(self) -> np.ndarray:
        """The vehicle vector the compiled code uses."""
        return self._p

    def derivative(
        self, state: State, cmd: np.ndarray, wind: np.ndarray | None = None
    ) -> np.ndarray:
        """(17,) time derivative of the packed state."""
        c = np.clip(
            np.asarray(cmd, dtype=float), self.vehicle.rotor_speed_min, self.vehicle.rotor_speed_max
        )
        return K.derivative(
            state.pack(), c, self._p, np.zeros(3) if wind is None else np.asarray(wind, float)
        )

    def step(
        self, state: State, cmd: np.ndarray, dt: float, wind: np.ndarray | None = None
    ) -> State:
        """State after dt seconds (one RK4 step) with rotor-speed commands cmd (4,) rad/s."""
        if not (np.isfinite(dt) and 0 < dt <= 0.05):
            raise ControlError(f"step size dt must be in (0, 0.05] s, got {dt}")
        c = np.asarray(cmd, dtype=float)
        if c.shape != (4,) or not np.all(np.isfinite(c)):
            raise ControlError(f"rotor-speed command: expected 4 finite numbers, got {c.tolist()}")
        c = np.clip(c, self.vehicle.rotor_speed_min, self.vehicle.rotor_speed_max)
        w = np.zeros(3) if wind is None else np.asarray(wind, dtype=float)
        return State.unpack(K.rk4_step(state.pack(), c, self._p, w, float(dt)))
