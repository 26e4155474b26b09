"""The Crazyflie firmware's own code as quadlab components: its controllers (Mellinger, Lee,
Brescianini, PID), its power distribution and its high-level commander's planner.

This is the one adapter module for ``cffirmware`` (the firmware's SWIG bindings, GPL-3.0, an
optional extra imported here only, lazily): SWIG structs never leave it. The loops tick
the firmware compiled (``control._firmware_kernel``): this module hands that kernel the
addresses of the bindings' C functions and numpy views of their structs, after checking
at every controller's construction that each field the kernel touches is the one the
bindings' accessors reach (``_check_layout``; bindings of another layout are refused by
name). A firmware flight costs about 2 us a tick that way, against about 26 us through
SWIG's accessors (``AccessorController``, kept as the reference; ``bench_firmware``).
Build or install it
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

import ctypes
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


_C_FUNCTIONS = {
    "mellinger": "controllerMellinger",
    "lee": "controllerLee",
    "brescianini": "controllerBrescianini",
    "pid": "controllerPid",
}
"""Each firmware controller's C function (``_firmware_kernel`` calls it by address)."""


def _extension_path(fw: ModuleType) -> str:
    """The file of the bindings' compiled extension (``_cffirmware``)."""
    ext = getattr(fw, "_cffirmware", None) or importlib.import_module("_cffirmware")
    return str(ext.__file__)


def _address(lib: ctypes.CDLL, name: str) -> int:
    """The address of C function ``name`` in ``lib``; ControlError when it is missing."""
    try:
        return int(ctypes.cast(getattr(lib, name), ctypes.c_void_p).value or 0)
    except AttributeError:
        raise ControlError(
            f"the firmware bindings export no {name}: rebuild them ({INSTALL_HINT})"
        ) from None


def _view(obj: Any, ctype: Any, count: int) -> np.ndarray:
    """A numpy view (count,) of ``ctype`` values over the memory of SWIG struct ``obj``
    (the struct must outlive it: its FirmwareController holds both)."""
    return np.ctypeslib.as_array((ctype * count).from_address(int(obj.this)))


def _struct_views(fc: FirmwareController) -> tuple[np.ndarray, ...]:
    """The views ``_firmware_kernel`` writes and reads: state and sensors (float32),
    setpoint (float32, int32), control (float32, int32), motors (int32)."""
    FK = fc._k
    f32, i32 = ctypes.c_float, ctypes.c_int32
    return (
        _view(fc.state, f32, FK.STATE_WORDS),
        _view(fc.sensors, f32, FK.SENSOR_WORDS),
        _view(fc.setpoint, f32, FK.SETPOINT_WORDS),
        _view(fc.setpoint, i32, FK.SETPOINT_WORDS),
        _view(fc.control, f32, FK.CONTROL_WORDS),
        _view(fc.control, i32, FK.CONTROL_WORDS),
        _view(fc._uncapped, i32, 4),
    )


def _layout(FK: ModuleType) -> list[tuple[str, str, int, int]]:
    """(struct, field path, view index in ``_struct_views``, word) of every field the
    compiled tick touches."""
    xyz = ("x", "y", "z")
    rpy = ("roll", "pitch", "yaw")
    rows = [("state", f"attitude.{a}", 0, FK.STATE_RPY + i) for i, a in enumerate(rpy)]
    rows += [
        ("state", f"attitudeQuaternion.{a}", 0, FK.STATE_QUAT + i)
        for i, a in enumerate((*xyz, "w"))
    ]
    rows += [("state", f"position.{a}", 0, FK.STATE_POS + i) for i, a in enumerate(xyz)]
    rows += [("state", f"velocity.{a}", 0, FK.STATE_VEL + i) for i, a in enumerate(xyz)]
    rows += [("sensors", f"gyro.{a}", 1, FK.GYRO + i) for i, a in enumerate(xyz)]
    for name, word in (
        ("attitude", FK.SETPOINT_RPY),
        ("attitudeRate", FK.SETPOINT_RATE),
    ):
        rows += [("setpoint", f"{name}.{a}", 2, word + i) for i, a in enumerate(rpy)]
    rows.append(("setpoint", "thrust", 2, FK.SETPOINT_THRUST))
    for name, word in (
        ("position", FK.SETPOINT_POS),
        ("velocity", FK.SETPOINT_VEL),
        ("acceleration", FK.SETPOINT_ACC),
        ("jerk", FK.SETPOINT_JERK),
    ):
        rows += [("setpoint", f"{name}.{a}", 2, word + i) for i, a in enumerate(xyz)]
    modes = (*xyz, *rpy, "quat")
    rows += [("setpoint", f"mode.{a}", 3, FK.SETPOINT_MODE + i) for i, a in enumerate(modes)]
    rows.append(("control", "thrust", 4, FK.CONTROL_LEGACY_THRUST))
    rows += [
        ("control", a, 4, i) for i, a in enumerate(("thrustSi", "torqueX", "torqueY", "torqueZ"))
    ]
    rows.append(("control", "controlMode", 5, FK.CONTROL_MODE))
    rows += [("_uncapped", f"motors.m{i + 1}", 6, i) for i in range(4)]
    return rows


def _check_layout(fw: ModuleType, fc: FirmwareController, views: tuple[np.ndarray, ...]) -> None:
    """Check that the compiled tick's view of every field it touches is the field the
    bindings' accessors reach (a value written through one is read through the other)
    and that the enums have the header's values; ControlError naming the first that is
    not (bindings of another layout); ``views`` are the controller's (``_struct_views``).
    The structs are left zeroed, as created."""
    FK = fc._k
    enums = (
        ("modeDisable", FK.MODE_DISABLE),
        ("modeAbs", FK.MODE_ABS),
        ("controlModeForceTorque", FK.CONTROL_MODE_FORCE_TORQUE),
    )
    for name, value in enums:
        if getattr(fw, name) != value:
            raise ControlError(f"the firmware bindings' {name} is {getattr(fw, name)}, not {value}")
    for n, (struct, path, view, word) in enumerate(_layout(FK)):
        *outer, leaf = path.split(".")
        obj = getattr(fc, struct)
        for part in outer:
            obj = getattr(obj, part)
        sentinel = 2 + n  # exact in every type involved
        setattr(obj, leaf, sentinel)
        seen = views[view][word]
        for v in views:
            v[:] = 0
        if seen != sentinel:
            raise ControlError(
                f"the firmware bindings' {struct}.{path} is not where quadlab's compiled "
                f"firmware tick expects it (firmware 2a18fc2's layout): rebuild them "
                f"({INSTALL_HINT})"
            )


class FirmwareController:
    """One firmware controller with its structs: feed it the state and a setpoint, tick it,
    read the four motor thrusts.

    Args:
        name: one of FIRMWARE_CONTROLLERS.
        vehicle: the vehicle the controller believes (its mass goes into Mellinger and Lee).

    The PID and Brescianini controllers keep their state in C globals: only one such flight
    may run in a process at a time (a new FirmwareController resets it: PID through the
    reset the firmware makes on a change of setpoint mode, see ``__init__``).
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
        me = 0  # the controller's struct (PID and Brescianini keep their state in globals)
        if name == "mellinger":
            self._m = fw.controllerMellinger_t()
            fw.controllerMellingerInit(self._m)
            self._m.mass = vehicle.mass
            if vehicle.mellinger_mass_thrust is not None:
                self._m.massThrust = vehicle.mellinger_mass_thrust
            me = int(self._m.this)
        elif name == "lee":
            self._m = fw.controllerLee_t()
            fw.controllerLeeInit(self._m)
            self._m.mass = vehicle.mass
            me = int(self._m.this)
        elif name == "brescianini":
            fw.controllerBrescianiniInit()
        else:
            fw.controllerPidInit()
        from quadlab.control import _firmware_kernel as FK

        self._k = FK
        views = _struct_views(self)
        self._st, self._sens, self._sp, self._sp32 = views[:4]
        self._ctl, self._ctl32, self._mot = views[4:]
        lib = ctypes.CDLL(_extension_path(fw))  # the loaded extension: the same code
        self.handles = np.array(
            [
                _address(lib, _C_FUNCTIONS[name]),
                me,
                int(me != 0),
                int(self.control.this),
                int(self.setpoint.this),
                int(self.sensors.this),
                int(self.state.this),
                _address(lib, "powerDistribution"),
                int(self._uncapped.this),
            ],
            dtype=np.int64,
        )
        """(9,) the C addresses ``_firmware_kernel`` calls and writes through (its
        docstring), checked against the bindings' accessors (``_check_layout``)."""
        _check_layout(fw, self, views)
        if name == "pid":
            # PID keeps its state in globals that its init does not reset (the attitude
            # loop's init returns once initialised); the firmware resets them when the
            # setpoint's mode changes, as at take-off from idle. One idle tick (every mode
            # disabled, as the zeroed setpoint is) makes the first real tick such a change,
            # so every PID flight starts as the first one in a process does.
            FK.controller_step(self.handles, self._ctl, self._ctl32, self._mot, 0, np.zeros(4))
            for v in views:
                v[:] = 0
        # before its first output the motors hold the vehicle's weight (it starts in hover)
        self._last = np.full(4, vehicle.mass * GRAVITY / 4.0)
        self.nan_outputs = 0
        """Ticks at which the controller returned a non-finite output (the previous motor
        command was kept)."""

    # ------------------------------------------------------------------ inputs
    def set_state(self, s: np.ndarray) -> None:
        """The state estimate the firmware sees, from a quadlab state s (17,) (x, v,
        q [i, j, k, w], body rates): ``_firmware_kernel.write_state``."""
        self._k.write_state(self._st, self._sens, np.asarray(s, dtype=float))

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
        ev = np.empty(16)  # the words of a traj_eval
        ev[0:3], ev[3:6], ev[6:9], ev[9:12], ev[12:15] = pos, vel, acc, jerk, omega
        ev[15] = yaw
        self._k.write_full_state(self._sp, self._sp32, ev)

    def set_position(self, pos: Any, yaw: float) -> None:
        """A position-only setpoint as cflib's ``send_position_setpoint`` streams it
        (the commander's position packet): position (3,) m, yaw (rad), no velocity or
        acceleration feed-forward."""
        ev = np.zeros(16)
        ev[0:3] = pos
        ev[15] = yaw
        self._k.write_full_state(self._sp, self._sp32, ev)

    def set_attitude(self, thrust: float, rotation: np.ndarray, rates: np.ndarray) -> None:
        """An attitude setpoint as an offboard controller sends it: collective thrust (N),
        desired rotation (3, 3) body to world, desired body rates (3,) rad/s (feedforward)."""
        self._k.write_attitude(
            self._sp,
            self._sp32,
            float(thrust),
            np.asarray(rotation, dtype=float),
            np.asarray(rates, dtype=float),
            FIRMWARE_MAX_THRUST,
        )

    def kernel_args(self) -> tuple:
        """The controller's arguments of ``_firmware_kernel.fly_ticks`` (handles, the
        structs' views, whether it computes every tick)."""
        return (
            self.handles,
            self._st,
            self._sens,
            self._sp,
            self._sp32,
            self._ctl,
            self._ctl32,
            self._mot,
            self.name == "brescianini",
        )

    # ------------------------------------------------------------------ output
    @property
    def last_output(self) -> np.ndarray:
        """(4,) the controller's last uncapped commands, N per motor (before its first
        output: the vehicle's weight shared out, as it starts in hover)."""
        return self._last.copy()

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
        if not self._k.controller_step(
            self.handles, self._ctl, self._ctl32, self._mot, tick, self._last
        ):
            self.nan_outputs += 1
        return self._last.copy()


class AccessorController:
    """A firmware controller driven through the bindings' accessors and SWIG calls alone,
    field by field: the way quadlab ticked the firmware before ``_firmware_kernel``, kept
    as the reference the compiled tick is tested (tests/control/test_firmware_kernel.py)
    and benchmarked (``bench_firmware``) against. The same interface as
    FirmwareController's inputs and ``step``; about 13x slower a tick (``bench_firmware``)."""

    def __init__(self, name: str, vehicle: VehicleParams) -> None:
        if name not in FIRMWARE_CONTROLLERS:
            raise ControlError(
                f"unknown firmware controller {name!r} (expected one of {FIRMWARE_CONTROLLERS})"
            )
        fw = self._fw = firmware_module()
        self.state, self.setpoint = fw.state_t(), fw.setpoint_t()
        self.sensors, self.control = fw.sensorData_t(), fw.control_t()
        self._out = fw.motors_thrust_uncapped_t()
        if name in ("mellinger", "lee"):
            m = fw.controllerMellinger_t() if name == "mellinger" else fw.controllerLee_t()
            (fw.controllerMellingerInit if name == "mellinger" else fw.controllerLeeInit)(m)
            m.mass = vehicle.mass
            if name == "mellinger" and vehicle.mellinger_mass_thrust is not None:
                m.massThrust = vehicle.mellinger_mass_thrust
            call = getattr(fw, _C_FUNCTIONS[name])
            self._run = lambda tick: call(
                m, self.control, self.setpoint, self.sensors, self.state, tick
            )
        else:
            getattr(fw, _C_FUNCTIONS[name] + "Init")()
            call = getattr(fw, _C_FUNCTIONS[name])
            self._run = lambda tick: call(
                self.control, self.setpoint, self.sensors, self.state, tick
            )
            if name == "pid":  # the idle tick that resets PID's globals (FirmwareController)
                self._run(0)
                self.control = fw.control_t()

    def set_state(self, s: np.ndarray) -> None:
        """As FirmwareController.set_state, field by field."""
        st, se = self.state, self.sensors
        x, y, z, vx, vy, vz, qx, qy, qz, qw, wx, wy, wz = np.asarray(s)[:13].tolist()
        st.position.x, st.position.y, st.position.z = x, y, z
        st.velocity.x, st.velocity.y, st.velocity.z = vx, vy, vz
        q = st.attitudeQuaternion
        q.x, q.y, q.z, q.w = qx, qy, qz, qw
        a = st.attitude
        a.roll = math.degrees(math.atan2(2 * (qw * qx + qy * qz), 1 - 2 * (qx * qx + qy * qy)))
        a.pitch = -math.degrees(math.asin(max(-1.0, min(1.0, 2 * (qw * qy - qz * qx)))))
        a.yaw = math.degrees(math.atan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz)))
        se.gyro.x, se.gyro.y, se.gyro.z = math.degrees(wx), math.degrees(wy), math.degrees(wz)

    def set_full_state(
        self, pos: Any, vel: Any, acc: Any, jerk: Any, yaw: float, omega: Any
    ) -> None:
        """As FirmwareController.set_full_state, field by field."""
        fw, sp = self._fw, self.setpoint
        for vec, v in (
            (sp.position, pos),
            (sp.velocity, vel),
            (sp.acceleration, acc),
            (sp.jerk, jerk),
        ):
            vec.x, vec.y, vec.z = float(v[0]), float(v[1]), float(v[2])
        r = sp.attitudeRate
        r.roll, r.pitch, r.yaw = (math.degrees(w) for w in omega)
        sp.attitude.yaw = math.degrees(yaw)
        m = sp.mode
        m.x = m.y = m.z = m.yaw = fw.modeAbs
        m.roll = m.pitch = m.quat = fw.modeDisable

    def set_attitude(self, thrust: float, rotation: np.ndarray, rates: np.ndarray) -> None:
        """As FirmwareController.set_attitude, field by field."""
        fw, sp, r = self._fw, self.setpoint, rotation
        sp.thrust = max(0.0, min(thrust / FIRMWARE_MAX_THRUST, 1.0)) * PWM_MAX
        a = sp.attitude
        a.roll = math.degrees(math.atan2(r[2, 1], r[2, 2]))
        a.pitch = -math.degrees(math.asin(max(-1.0, min(1.0, -r[2, 0]))))  # legacy sign
        a.yaw = math.degrees(math.atan2(r[1, 0], r[0, 0]))
        w = sp.attitudeRate
        w.roll, w.pitch, w.yaw = (math.degrees(x) for x in rates)
        m = sp.mode
        m.x = m.y = m.z = m.quat = fw.modeDisable
        m.roll = m.pitch = m.yaw = fw.modeAbs

    def step(self, tick: int) -> np.ndarray:
        """As FirmwareController.step (without its guard against a non-finite output)."""
        self._run(tick)
        self._fw.powerDistribution(self.control, self._out)
        mo = self._out.motors
        cmd = (mo.m1, mo.m2, mo.m3, mo.m4)
        return np.array([cmd[i] for i in ROTOR_MOTORS]) * _THRUST_PER_COUNT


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

    def goals(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """((N, 16), (N,)) the planner's goals at times (N,) s as ``traj_eval`` words
        (position, velocity, acceleration, jerk, body rates, yaw; SI, rad) and whether each
        is valid (``is_traj_eval_valid``), as the high-level commander gets them."""
        fw = self._fw
        from quadlab.control._firmware_kernel import TRAJ_EVAL_WORDS

        out = np.empty((len(times), TRAJ_EVAL_WORDS), dtype=np.float32)
        valid = np.empty(len(times), dtype=bool)
        row = out.itemsize * TRAJ_EVAL_WORDS
        base = out.ctypes.data
        for i, t in enumerate(np.asarray(times, dtype=float).tolist()):
            ev = fw.plan_current_goal(self.planner, t)
            valid[i] = fw.is_traj_eval_valid(ev)
            ctypes.memmove(base + i * row, int(ev.this), row)
        if len(times) and valid[0]:
            _check_eval(fw.plan_current_goal(self.planner, float(times[0])), out[0])
        return out.astype(float), valid


def _check_eval(ev: Any, words: np.ndarray) -> None:
    """ControlError unless ``words`` (16,) copied from traj_eval ``ev`` are its fields in
    ``pptraj.h``'s order (pos, vel, acc, jerk, omega, yaw), read through the bindings."""
    fields = [
        getattr(getattr(ev, v), a) for v in ("pos", "vel", "acc", "jerk", "omega") for a in "xyz"
    ]
    if not np.array_equal(np.array([*fields, ev.yaw], dtype=np.float32), words):
        raise ControlError(
            "the firmware bindings' traj_eval is not laid out as quadlab's compiled firmware "
            f"tick expects (firmware 2a18fc2's pptraj.h): rebuild them ({INSTALL_HINT})"
        )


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
