"""The Crazyflie firmware's own code as quadlab components: its controllers (Mellinger, Lee,
Brescianini, PID), its power distribution and its high-level commander's planner.

This is the one adapter module for ``cffirmware`` (the firmware's SWIG bindings, GPL-3.0, an
optional extra imported here only, lazily): SWIG structs never leave it. Build or install it
with ``pip install ../shared/crazyflie-firmware/cffirmware-*.whl`` (or, from a firmware
checkout, ``make bindings_python``; see README).

Conventions handled here (checked on firmware 2a18fc2):
- the firmware's stabilizer loop ticks at 1 kHz (FIRMWARE_RATE); each controller decides at
  which ticks it runs (Mellinger and Lee 500 Hz, PID attitude 500 Hz / position 100 Hz,
  Brescianini 100 Hz outer loop); its last output is kept in between, as ``stabilizer.c``
  keeps its static ``control``;
- state attitude in degrees with the legacy inverted pitch; gyro in deg/s; the quaternion
  by its named fields x, y, z, w; setpoint yaw in degrees, rates in deg/s;
- motors: firmware motor M1 is front right, M2 back right, M3 back left, M4 front left;
  quadlab's rotors 1..4 are front left, front right, back right, back left (ROTOR_MOTORS).

Motor model (command to thrust): with battery compensation (enabled in this build and in
the lab's firmware) the power distribution's output is linear in thrust, 65535 =
THRUST_MAX_PER_MOTOR = 0.12 N per motor (the firmware's THRUST_MAX,
``powerDistributionGetMaxThrust()`` = 0.48 N for four). ``FirmwareController.step``
returns that output *uncapped*, as ``stabilizer.c`` hands it on: the battery compensation
and then the cap at full duty follow (``control.battery_compensation``, the motor stage
``VehicleParams.firmware_thrust``), so a controller whose collective thrust has no cap
(Mellinger, Lee: UNCAPPED_COLLECTIVE) may drive the motors past 0.12 N up to full duty,
as the logged NanoBench Mellinger flights do. PID's position loop and an offboard
attitude setpoint stop the collective command at 65535 per motor: 0.48 N, 16.0 m/s^2 for
the 30 g vehicle above 3.08 V (``firmware_max_thrust_accel``). The system-identified
Crazyflie 2.x motor curve (IMRCLab crazyflie-system-id, as Crazyswarm2 uses it: thrust g
= 1.71479058e-9 pwm^2 + 8.80284482e-5 pwm - 0.221, ``sysid_thrust``) gives 0.127 N at full
duty. The thrust then reaches the rotors through the vehicle's first-order motor lag
(rotor speed sqrt(thrust / k_thrust), at most the rotor model's full speed).

Parameters: the Mellinger and Lee ``mass`` fields are set to the controlling vehicle's mass
(0.030 kg; the firmware's default is 0.029), one source of truth with quadlab's controller.
The arm (0.046 m) and thrust-to-torque ratio (THRUST2TORQUE) are compiled into the firmware's
force-torque mixer and cannot be set; quadlab's vehicle (0.043 m arm, k_moment / k_thrust =
0.034 m, RotorPy's figures) differs, so Lee's and Brescianini's roll/pitch torques come out
7 % weaker and their yaw torque stronger than they ask, as on a vehicle whose model the
firmware does not know exactly. Mellinger's legacy output uses its own gains and
``massThrust`` (132000 per N, against 65535 / 0.48 = 136531 for this motor model: its
integral term absorbs the 3 %).
"""

from __future__ import annotations

import importlib
import math
from types import ModuleType
from typing import Any

import numpy as np
from quadlab.control.battery_compensation import THRUST_MAX
from quadlab.control.errors import ControlError
from quadlab.control.vehicle import GRAVITY, VehicleParams

FIRMWARE_CONTROLLERS = ("mellinger", "lee", "brescianini", "pid")
"""The firmware's controllers by name."""
UNCAPPED_COLLECTIVE = ("mellinger", "lee")
"""The firmware controllers whose collective thrust command has no cap (Mellinger's
``massThrust * current_thrust``, Lee's ``thrustSi``): the motor stage alone limits them.
PID's position loop constrains its thrust to 65535; Brescianini's to its coll_max (18 m/s^2
at CF_MASS, about 65535 per motor), taken here as capped."""
FIRMWARE_RATE = 1000.0
"""Hz: the firmware's stabilizer loop (``tick`` counts its periods)."""
HL_COMMANDER_RATE = 100.0
"""Hz: the high-level commander's setpoint rate (RATE_HL_COMMANDER)."""
PWM_MAX = 65535
THRUST_MAX_PER_MOTOR = THRUST_MAX
"""N: thrust of a full (65535) power-distribution command per motor (firmware THRUST_MAX)."""
_THRUST_PER_COUNT = THRUST_MAX_PER_MOTOR / PWM_MAX
FIRMWARE_MAX_THRUST = 4 * THRUST_MAX_PER_MOTOR
"""N: collective thrust ceiling of every firmware loop (powerDistributionGetMaxThrust())."""
ROTOR_MOTORS = (3, 0, 1, 2)
"""Firmware motor index (0 = M1) of quadlab's rotors 1..4 (front left, front right, back
right, back left)."""
INSTALL_HINT = (
    "install the Crazyflie firmware bindings: pip install "
    "../shared/crazyflie-firmware/cffirmware-*.whl (or build them from a firmware checkout "
    "with 'make bindings_python')"
)


class FirmwareMissing(ControlError):
    """The firmware bindings (cffirmware) are not installed."""


def firmware_module() -> ModuleType:
    """The ``cffirmware`` module, or FirmwareMissing saying how to install it."""
    try:
        return importlib.import_module("cffirmware")
    except ImportError as exc:
        raise FirmwareMissing(
            f"the Crazyflie firmware loops need cffirmware ({exc}): {INSTALL_HINT}"
        ) from None


def firmware_available() -> bool:
    """Whether cffirmware imports."""
    try:
        firmware_module()
    except FirmwareMissing:
        return False
    return True


def firmware_max_thrust_accel(vehicle: VehicleParams, collective_capped: bool = True) -> float:
    """Collective thrust per unit mass a firmware loop can command, m/s^2: the most the
    drone makes through the firmware's motor stage on its battery
    (``VehicleParams.firmware_ceiling``; with ``collective_capped``, a full command: 0.48 N
    for the default vehicle above 3.08 V) over its mass."""
    return vehicle.firmware_ceiling(collective_capped) / vehicle.mass


def mellinger_hover_mass_thrust(vehicle: VehicleParams) -> float:
    """Counts per N: the ``ctrlMel.massThrust`` at which Mellinger's hover command (its
    mass times g) makes ``vehicle`` hold its weight on its battery through the firmware's
    motor stage, so that its height integral (capped by ``i_range_z``) holds nothing.
    The firmware's default, 132000, suits the drone its curve describes (136531 would be
    exact); a drone that gets less thrust per command than the firmware believes needs
    more, or it hangs below its setpoint: the NanoBench drone's Mellinger flights hang
    9-11 cm low, its calibrated model 12.6 cm at 132000 and none at this value (220000 on
    3.9 V; tests/control/test_battery_compensation.py). Raises ControlError when the
    drone cannot hold its weight at full duty."""
    from scipy.optimize import brentq

    weight = vehicle.mass * GRAVITY

    def short(t: float) -> float:  # collective made of a per-motor command t, minus weight
        return 4.0 * float(vehicle.firmware_thrust(np.full(4, t))[0]) - weight

    top = 0.5  # N per motor: past full duty on any battery
    if short(top) < 0:
        raise ControlError(
            f"vehicle {vehicle.name}: cannot hold its weight at full duty on {vehicle.battery:g} V"
        )
    t = brentq(short, weight / 40.0, top, xtol=1e-9)
    return t / _THRUST_PER_COUNT / weight


def motor_thrust(command: np.ndarray) -> np.ndarray:
    """Thrust (N) per motor of power-distribution commands (0..65535, battery compensated)."""
    return np.asarray(command, dtype=float) * _THRUST_PER_COUNT


def sysid_thrust(pwm: np.ndarray) -> np.ndarray:
    """Thrust (N) of an uncompensated duty cycle pwm (0..65535), the system-identified
    Crazyflie 2.x curve (IMRCLab crazyflie-system-id); 0.127 N at full duty."""
    p = np.asarray(pwm, dtype=float)
    grams = 1.71479058e-9 * p**2 + 8.80284482e-5 * p - 0.221
    return np.maximum(grams, 0.0) * GRAVITY * 1e-3


def _rpy_from_rotation(r: np.ndarray) -> tuple[float, float, float]:
    """Roll, pitch, yaw (rad, ZYX) of a rotation matrix (3, 3)."""
    pitch = math.asin(max(-1.0, min(1.0, -r[2, 0])))
    return math.atan2(r[2, 1], r[2, 2]), pitch, math.atan2(r[1, 0], r[0, 0])


class FirmwareController:
    """One firmware controller with its structs: feed it the state and a setpoint, tick it,
    read the four motor thrusts.

    Args:
        name: one of FIRMWARE_CONTROLLERS.
        vehicle: the vehicle the controller believes (its mass goes into Mellinger and Lee).

    The PID controller keeps its state in C globals: only one PID flight may run in a
    process at a time (a new FirmwareController("pid") resets it).
    """

    def __init__(self, name: str, vehicle: VehicleParams) -> None:
        if name not in FIRMWARE_CONTROLLERS:
            raise ControlError(
                f"unknown firmware controller {name!r} (expected one of {FIRMWARE_CONTROLLERS})"
            )
        fw = firmware_module()
        self.name = name
        self._fw = fw
        self.setpoint = fw.setpoint_t()
        self.state = fw.state_t()
        self.sensors = fw.sensorData_t()
        self.control = fw.control_t()
        self._uncapped = fw.motors_thrust_uncapped_t()
        self._motors = self._uncapped.motors
        if name == "mellinger":
            self._m = fw.controllerMellinger_t()
            fw.controllerMellingerInit(self._m)
            self._m.mass = vehicle.mass
            if vehicle.mellinger_mass_thrust is not None:
                self._m.massThrust = vehicle.mellinger_mass_thrust
            self._call = lambda tick: fw.controllerMellinger(
                self._m, self.control, self.setpoint, self.sensors, self.state, tick
            )
        elif name == "lee":
            self._m = fw.controllerLee_t()
            fw.controllerLeeInit(self._m)
            self._m.mass = vehicle.mass
            self._call = lambda tick: fw.controllerLee(
                self._m, self.control, self.setpoint, self.sensors, self.state, tick
            )
        elif name == "brescianini":
            fw.controllerBrescianiniInit()
            self._call = lambda tick: fw.controllerBrescianini(
                self.control, self.setpoint, self.sensors, self.state, tick
            )
        else:
            fw.controllerPidInit()
            self._call = lambda tick: fw.controllerPid(
                self.control, self.setpoint, self.sensors, self.state, tick
            )
        # proxies into the structs, fetched once (each SWIG member access builds one)
        st, sp = self.state, self.setpoint
        self._pos, self._vel = st.position, st.velocity
        self._quat, self._att = st.attitudeQuaternion, st.attitude
        self._gyro = self.sensors.gyro
        self._sp_pos, self._sp_vel = sp.position, sp.velocity
        self._sp_acc, self._sp_jerk = sp.acceleration, sp.jerk
        self._sp_att, self._sp_rate = sp.attitude, sp.attitudeRate
        self._mode = sp.mode
        # before its first output the motors hold the vehicle's weight (it starts in hover)
        self._last = np.full(4, vehicle.mass * GRAVITY / 4.0)
        self.nan_outputs = 0
        """Ticks at which the controller returned a non-finite output (the previous motor
        command was kept)."""

    # ------------------------------------------------------------------ inputs
    def set_state(self, s: np.ndarray) -> None:
        """The state estimate the firmware sees, from a quadlab state s (17,) (x, v,
        q [i, j, k, w], body rates)."""
        p, v, q, att, g = self._pos, self._vel, self._quat, self._att, self._gyro
        x, y, z, vx, vy, vz, qx, qy, qz, qw, wx, wy, wz = s[:13].tolist()  # one conversion
        p.x, p.y, p.z = x, y, z
        v.x, v.y, v.z = vx, vy, vz
        q.x, q.y, q.z, q.w = qx, qy, qz, qw
        roll = math.atan2(2 * (qw * qx + qy * qz), 1 - 2 * (qx * qx + qy * qy))
        pitch = math.asin(max(-1.0, min(1.0, 2 * (qw * qy - qz * qx))))
        yaw = math.atan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
        att.roll, att.pitch, att.yaw = (
            math.degrees(roll),
            -math.degrees(pitch),  # the legacy convention: pitch inverted
            math.degrees(yaw),
        )
        g.x, g.y, g.z = math.degrees(wx), math.degrees(wy), math.degrees(wz)

    def set_full_state(
        self,
        pos: Any,
        vel: Any,
        acc: Any,
        jerk: Any,
        yaw: float,
        omega: Any,
    ) -> None:
        """A full-state setpoint as the high-level commander writes it: position (m),
        velocity, acceleration, jerk (3 each, SI), yaw (rad), body rates omega (rad/s)."""
        fw, m = self._fw, self._mode
        self._sp_pos.x, self._sp_pos.y, self._sp_pos.z = pos[0], pos[1], pos[2]
        self._sp_vel.x, self._sp_vel.y, self._sp_vel.z = vel[0], vel[1], vel[2]
        self._sp_acc.x, self._sp_acc.y, self._sp_acc.z = acc[0], acc[1], acc[2]
        self._sp_jerk.x, self._sp_jerk.y, self._sp_jerk.z = jerk[0], jerk[1], jerk[2]
        self._sp_att.yaw = math.degrees(yaw)
        self._set_rates(omega)
        m.x = m.y = m.z = fw.modeAbs
        m.roll = m.pitch = m.quat = fw.modeDisable
        m.yaw = fw.modeAbs

    def set_position(self, pos: Any, yaw: float) -> None:
        """A position-only setpoint as cflib's ``send_position_setpoint`` streams it
        (the commander's position packet): position (3,) m, yaw (rad), no velocity or
        acceleration feed-forward."""
        fw, m = self._fw, self._mode
        self.set_full_state(pos, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), yaw, (0, 0, 0))
        m.x = m.y = m.z = fw.modeAbs
        m.yaw = fw.modeAbs

    def _set_rates(self, omega: Any) -> None:
        """Setpoint body rates from omega (3,) rad/s (the firmware takes deg/s)."""
        r = self._sp_rate
        r.roll, r.pitch, r.yaw = (
            math.degrees(omega[0]),
            math.degrees(omega[1]),
            math.degrees(omega[2]),
        )

    def set_attitude(self, thrust: float, rotation: np.ndarray, rates: np.ndarray) -> None:
        """An attitude setpoint as an offboard controller sends it: collective thrust (N),
        desired rotation (3, 3) body to world, desired body rates (3,) rad/s (feedforward)."""
        fw, m = self._fw, self._mode
        roll, pitch, yaw = _rpy_from_rotation(rotation)
        self.setpoint.thrust = max(0.0, min(thrust / FIRMWARE_MAX_THRUST, 1.0)) * PWM_MAX
        a = self._sp_att
        a.roll, a.pitch, a.yaw = math.degrees(roll), -math.degrees(pitch), math.degrees(yaw)
        self._set_rates(rates)
        m.x = m.y = m.z = fw.modeDisable
        m.roll = m.pitch = m.yaw = fw.modeAbs
        m.quat = fw.modeDisable

    # ------------------------------------------------------------------ output
    def idle_at(self, tick: int) -> bool:
        """Whether the controller computes nothing at ``tick``: Mellinger, Lee and PID run
        at 500 Hz (``RATE_DO_EXECUTE(ATTITUDE_RATE, tick)``; PID's 100 Hz position loop on
        the same even ticks), so on odd ticks their output is the last one and a loop may
        skip writing the state and stepping (the same motor commands, half the calls).
        Brescianini controls body rates every tick: never idle."""
        return tick % 2 == 1 and self.name != "brescianini"

    def step(self, tick: int) -> np.ndarray:
        """Run the controller at firmware tick ``tick`` and the power distribution; returns
        its (4,) uncapped commands, N per motor in quadlab's rotor order (the last finite
        ones when the controller's output is not finite, counted in ``nan_outputs``). They
        may exceed THRUST_MAX_PER_MOTOR or fall below zero: the motor stage
        (``VehicleParams.firmware_thrust``) compensates and caps them, as the firmware does
        after the power distribution (the module's docstring)."""
        fw, c = self._fw, self.control
        self._call(tick)
        if c.controlMode == fw.controlModeForceTorque:
            vals = (c.thrustSi, c.torqueX, c.torqueY, c.torqueZ)
        else:
            vals = (c.thrust, float(c.roll), float(c.pitch), float(c.yaw))
        if not all(math.isfinite(x) for x in vals):
            self.nan_outputs += 1
            return self._last
        fw.powerDistribution(c, self._uncapped)
        mo, f = self._motors, _THRUST_PER_COUNT
        cmd = (mo.m1 * f, mo.m2 * f, mo.m3 * f, mo.m4 * f)
        self._last = np.array([cmd[i] for i in ROTOR_MOTORS])
        return self._last


class FirmwarePlanner:
    """The high-level commander's planner running one uploaded trajectory.

    Args:
        rows: (S, 33) Crazyflie rows (duration, then x, y, z, yaw coefficients, ascending
            powers of the piece's local time; ``trajopt.trajectory_files.crazyflie_rows``).
    """

    def __init__(self, rows: np.ndarray) -> None:
        fw = firmware_module()
        rows = np.asarray(rows, dtype=float)
        if rows.ndim != 2 or rows.shape[1] != 33 or len(rows) == 0:
            raise ControlError(f"Crazyflie rows: expected shape (S, 33), got {rows.shape}")
        self._fw = fw
        n = len(rows)
        traj = fw.piecewise_traj()
        traj.t_begin = 0.0
        traj.timescale = 1.0
        traj.shift = fw.mkvec(0.0, 0.0, 0.0)
        traj.n_pieces = n
        traj.pieces = fw.poly4d_malloc(n)
        for i, row in enumerate(rows):
            pc = fw.piecewise_get(traj, i)
            pc.duration = float(row[0])
            for dim in range(4):
                for k in range(8):
                    fw.poly4d_set(pc, dim, k, float(row[1 + 8 * dim + k]))
        self._traj = traj
        self.planner = fw.planner()
        fw.plan_init(self.planner)

    def __del__(self) -> None:
        traj = getattr(self, "_traj", None)
        if traj is not None:
            self._fw.poly4d_free(traj.pieces)
            self._traj = None

    def start(self, t: float = 0.0) -> None:
        """Start the trajectory at time t (s), absolute positions (not relative)."""
        fw = self._fw
        self._traj.t_begin = t
        code = fw.plan_start_trajectory(
            self.planner, self._traj, False, False, False, fw.mkvec(0.0, 0.0, 0.0), 0.0
        )
        if code != 0:
            raise ControlError(f"the firmware planner refused the trajectory (code {code})")

    def feed(self, controller: FirmwareController, t: float) -> bool:
        """Write the planner's goal at time t (s) into ``controller``'s setpoint as the
        high-level commander does (``crtpCommanderHighLevelGetSetpoint``); False (setpoint
        unchanged) when the evaluation is not valid."""
        fw = self._fw
        ev = fw.plan_current_goal(self.planner, t)
        if not fw.is_traj_eval_valid(ev):
            return False
        p, v, a, j, w = ev.pos, ev.vel, ev.acc, ev.jerk, ev.omega
        controller.set_full_state(
            (p.x, p.y, p.z),
            (v.x, v.y, v.z),
            (a.x, a.y, a.z),
            (j.x, j.y, j.z),
            ev.yaw,
            (w.x, w.y, w.z),
        )
        return True


def firmware_evaluate(rows: np.ndarray, times: np.ndarray) -> np.ndarray:
    """(N, 3) positions the firmware's own trajectory evaluation (float32,
    ``piecewise_eval``) gives for Crazyflie rows (S, 33) at times (N,) s."""
    fp = FirmwarePlanner(rows)
    fw = fp._fw
    out = np.empty((len(times), 3))
    for i, t in enumerate(np.asarray(times, dtype=float)):
        ev = fw.piecewise_eval(fp._traj, float(t))
        out[i] = (ev.pos.x, ev.pos.y, ev.pos.z)
    return out
