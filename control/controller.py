"""The report's SE(3) geometric controller (its equations 1-17).

    r_des'' = r_T'' - Kd (r' - r_T') - Kp (r - r_T)
    F_des   = m r_des'' + m g e_z,        u1 = b3 . F_des
    b3_des  = F_des / |F_des|,            b2_des = b3_des x a_psi / |b3_des x a_psi|
    R_des   = [b2_des x b3_des, b2_des, b3_des]
    e_R     = 1/2 (R_des^T R - R^T R_des)^vee,   e_w = w - w_des
    u2      = I (-K_R e_R - K_w e_w) + w x I w

w_des comes from the reference jerk by differential flatness (and the yaw rate); rotor
speeds follow from the allocation matrix with the saturation priority of ``allocate``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from quadlab.control import _kernels as K
from quadlab.control.errors import ControlError
from quadlab.control.gains import Gains, report_gains, rotorpy_gains
from quadlab.control.state import State
from quadlab.control.vehicle import CRAZYFLIE, VehicleParams
from quadlab.trajopt import FlatOutputs


@dataclass(frozen=True)
class ControlCommand:
    """rotor_speeds (4,) rad/s; thrust u1, N; moment (3,) N m."""

    rotor_speeds: np.ndarray
    thrust: float
    moment: np.ndarray


def flat_row(f: FlatOutputs) -> np.ndarray:
    """(17,) reference row of flat outputs (layout in control._kernels)."""
    row = np.concatenate(
        [f.x, f.x_dot, f.x_ddot, f.x_dddot, f.x_ddddot, [f.yaw, f.yaw_dot]]
    ).astype(float)
    if row.shape != (17,) or not np.all(np.isfinite(row)):
        raise ControlError(
            f"reference flat outputs must be finite (3,) vectors, got {row.tolist()}"
        )
    return row


ALLOCATIONS = ("priority", "direct")
"""How the controller turns thrust and moment into rotor speeds (see SE3Controller)."""


class SE3Controller:
    """Geometric controller for a vehicle.

    Args:
        vehicle: nominal parameters the controller believes (the plant may differ).
        gains: Gains; default the report's design (``report_gains()``).
        angular_feedforward: use w_des from the reference jerk (the report's e_w).
        allocation: "priority" (collective thrust kept first, then roll/pitch, then yaw;
            rotor thrusts never negative) or "direct" (the plain inverse of the mixer, as
            RotorPy's SE3Control does; the plant clips the speeds).
    """

    def __init__(
        self,
        vehicle: VehicleParams = CRAZYFLIE,
        gains: Gains | None = None,
        angular_feedforward: bool = True,
        allocation: str = "priority",
    ) -> None:
        if allocation not in ALLOCATIONS:
            raise ControlError(f"allocation must be one of {ALLOCATIONS}, got {allocation!r}")
        self.vehicle = vehicle
        self.gains = gains or report_gains()
        self.angular_feedforward = angular_feedforward
        self.allocation = allocation
        self._c = np.concatenate(
            [
                self.gains.vector(),
                [1.0 if angular_feedforward else 0.0, float(ALLOCATIONS.index(allocation))],
                vehicle.vector(),
            ]
        )

    @property
    def vector(self) -> np.ndarray:
        """The controller vector the compiled loop uses."""
        return self._c

    def update(self, t: float, state: State, flat: FlatOutputs) -> ControlCommand:
        """Command for ``state`` tracking ``flat`` (t is accepted for interface parity)."""
        state.check()
        cmd, u1, m = K.se3_control(state.pack(), flat_row(flat), self._c)
        return ControlCommand(cmd, float(u1), m)


def rotorpy_default_controller(vehicle: VehicleParams = CRAZYFLIE) -> SE3Controller:
    """RotorPy's SE3Control law with its default gains (no angular-rate feedforward, the
    mixer's plain inverse) as a quadlab controller: in quadlab's simulator it flies like
    RotorPy's controller in RotorPy's simulator (same positions to 1e-6 m, rotor saturation
    included; tested)."""
    return SE3Controller(vehicle, rotorpy_gains(), angular_feedforward=False, allocation="direct")
