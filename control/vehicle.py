"""Vehicle parameters: the Crazyflie 2.0 by default, others from a JSON file.

Sources of the Crazyflie figures (as RotorPy publishes them for its Crazyflie model):
mass, inertia, arm and the thrust / yaw-moment coefficients from Forster, "System
Identification of the Crazyflie 2.0 Nano Quadrocopter" (ETH, 2015) and Bitcraze's thrust
measurements (14.5 g of thrust per rotor at 2500 rad/s); the motor time constant from
Eschmann et al., "Data-Driven System Identification of Quadrotors Subject to Motor Delays"
(2024); rotor drag and induced-inflow coefficients from RotorPy's Crazyflie file.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, fields
from functools import cached_property
from pathlib import Path

import numpy as np
from quadlab.control.battery_compensation import (
    FIRMWARE_CUBIC,
    NOMINAL_BATTERY,
    compensated_ceiling,
    compensated_thrust,
    full_speed,
)
from quadlab.control.errors import ControlError

GRAVITY = 9.81
"""m/s^2, as RotorPy and the course simulator use."""
MIN_BATTERY = 2.0
"""V: below this the firmware's compensation stops the motors (a damaged battery)."""
MAX_FREEWHEEL = 1.5
"""V: the largest freewheel drop taken (a diode's is 0.2-0.8 V)."""


@dataclass(frozen=True)
class VehicleParams:
    """A quadrotor in X configuration (SI units).

    Attributes:
        mass: kg (Crazyflie 2.0: 0.030).
        inertia: (Ixx, Iyy, Izz), kg m^2 (1.43e-5, 1.43e-5, 2.89e-5).
        arm: centre-to-rotor distance, m (0.043); rotors at +-45 degrees.
        k_thrust: rotor thrust = k_thrust w^2, N/(rad/s)^2 (2.3e-8).
        k_moment: rotor yaw moment = k_moment w^2, N m/(rad/s)^2 (7.8e-10).
        rotor_speed_min, rotor_speed_max: rad/s (0, 2500).
        motor_time_constant: first-order motor lag, s (0.072 s, Eschmann et al. 2024).
        rotor_directions: yaw-moment sign of rotors 1..4 (1, -1, 1, -1); rotor i sits at
            arm * (cos, sin)(45 deg - 90 deg * (i - 1)), i.e. front-left first going clockwise.
        drag: whether aerodynamic drag acts (rotor drag and parasitic drag below).
        rotor_drag: (k_d, k_d, k_z) rotor drag / induced inflow, kg/rad
            (10.2506e-7, 10.2506e-7, 7.553e-7).
        body_drag: parasitic drag (c_Dx, c_Dy, c_Dz), N/(m/s)^2 (0 for the Crazyflie).
        rotor_height: m, the rotor hubs' height above the centre of mass along the body z
            axis, within +-arm (0, default). The rotor drag acts at the hubs, so in forward
            flight it pitches the body back, a moment the attitude loop has to hold
            (``calibration.body`` fits it from logged flights: 2.4 cm on NanoBench's
            Crazyflie 2.1, whose battery hangs under the board).
        motor_cubic: the drone's steady thrust per motor, c0..c3 in N per motor volt
            (v = vbat x duty / 65535), as ``quadlab calibrate`` fits it; None (default): the
            drone is the one the firmware believes, so a firmware loop's thrust command
            (``control.firmware``) is its thrust, up to the motor stage's cap
            (``firmware_thrust``).
        battery: V of the battery the firmware loops fly on (3.7, NOMINAL_BATTERY): the
            firmware's motor stage (``control.battery_compensation``) turns commands into
            duty against it (a full command is capped by it below 3.08 V, full duty always),
            and with ``motor_cubic`` it sets the full-duty rotor thrust of the direct loop
            too.
        freewheel_drop: V, with ``motor_cubic``: the motors run at vbat d - (1 - d)
            freewheel_drop on duty d (``battery_compensation.motor_volts``; 0, default: the
            firmware's vbat d).
        calibrated_speed: m/s, the fastest the flights this drone was calibrated on flew
            (``VehicleFile.max_speed``): beyond it the model (drag and its moment above
            all) is an extrapolation, and a trajectory's summary says so; None (default):
            no calibration, no such range. It changes no dynamics.
        mellinger_mass_thrust: the firmware parameter ``ctrlMel.massThrust`` (counts per N
            of collective thrust) the drone's Mellinger flies with; None: the firmware's
            default (132000). ``control.firmware.mellinger_hover_mass_thrust`` gives the
            value at which a calibrated drone's hover needs no height integral.
    """

    mass: float = 0.030
    inertia: tuple[float, float, float] = (1.43e-5, 1.43e-5, 2.89e-5)
    arm: float = 0.043
    k_thrust: float = 2.3e-8
    k_moment: float = 7.8e-10
    rotor_speed_min: float = 0.0
    rotor_speed_max: float = 2500.0
    motor_time_constant: float = 0.072
    rotor_directions: tuple[float, float, float, float] = (1.0, -1.0, 1.0, -1.0)
    drag: bool = True
    rotor_drag: tuple[float, float, float] = (10.2506e-7, 10.2506e-7, 7.553e-7)
    body_drag: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotor_height: float = 0.0
    motor_cubic: tuple[float, float, float, float] | None = None
    battery: float = NOMINAL_BATTERY
    freewheel_drop: float = 0.0
    mellinger_mass_thrust: float | None = None
    calibrated_speed: float | None = None
    name: str = field(default="crazyflie2", compare=False)

    def __post_init__(self) -> None:
        for f in ("mass", "arm", "k_thrust", "k_moment", "rotor_speed_max", "motor_time_constant"):
            v = getattr(self, f)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
                raise ControlError(f"vehicle {self.name}: {f} must be a positive number, got {v!r}")
        if len(self.inertia) != 3 or not all(np.isfinite(i) and i > 0 for i in self.inertia):
            raise ControlError(
                f"vehicle {self.name}: inertia must be 3 positive numbers, got {self.inertia!r}"
            )
        if not (0 <= self.rotor_speed_min < self.rotor_speed_max):
            raise ControlError(f"vehicle {self.name}: need 0 <= rotor_speed_min < rotor_speed_max")
        for f in ("rotor_drag", "body_drag"):
            v = getattr(self, f)
            if len(v) != 3 or not all(np.isfinite(x) and x >= 0 for x in v):
                raise ControlError(f"vehicle {self.name}: {f} must be 3 numbers >= 0, got {v!r}")
        if len(self.rotor_directions) != 4 or any(d not in (1, -1) for d in self.rotor_directions):
            raise ControlError(f"vehicle {self.name}: rotor_directions must be four of +1/-1")
        if not (isinstance(self.battery, (int, float)) and MIN_BATTERY < self.battery <= 4.4):
            raise ControlError(
                f"vehicle {self.name}: battery must be a voltage in ({MIN_BATTERY:g}, 4.4] V, "
                f"got {self.battery!r}"
            )
        h = self.rotor_height
        if not (isinstance(h, (int, float)) and np.isfinite(h) and abs(h) <= self.arm):
            raise ControlError(
                f"vehicle {self.name}: rotor_height must be a height in [-arm, arm] = "
                f"[{-self.arm:g}, {self.arm:g}] m, got {h!r}"
            )
        fw = self.freewheel_drop
        if not (isinstance(fw, (int, float)) and np.isfinite(fw) and 0 <= fw <= MAX_FREEWHEEL):
            raise ControlError(
                f"vehicle {self.name}: freewheel_drop must be a voltage in [0, "
                f"{MAX_FREEWHEEL:g}] V, got {fw!r}"
            )
        if fw > 0 and self.motor_cubic is None:
            raise ControlError(
                f"vehicle {self.name}: freewheel_drop belongs to a fitted motor_cubic (the "
                "firmware's own curve is in vbat x duty)"
            )
        cs = self.calibrated_speed
        if cs is not None and not (isinstance(cs, (int, float)) and np.isfinite(cs) and cs > 0):
            raise ControlError(
                f"vehicle {self.name}: calibrated_speed must be a positive speed (m/s) or "
                f"None, got {cs!r}"
            )
        m = self.mellinger_mass_thrust
        if m is not None and not (isinstance(m, (int, float)) and np.isfinite(m) and m > 0):
            raise ControlError(
                f"vehicle {self.name}: mellinger_mass_thrust must be a positive number, got {m!r}"
            )
        if self.motor_cubic is not None:
            c = self.motor_cubic
            if len(c) != 4 or not all(isinstance(x, (int, float)) and np.isfinite(x) for x in c):
                raise ControlError(
                    f"vehicle {self.name}: motor_cubic must be 4 finite numbers, got {c!r}"
                )
            if self.firmware_max_thrust <= 0:
                raise ControlError(
                    f"vehicle {self.name}: motor_cubic gives no thrust at full command on "
                    f"{self.battery:g} V"
                )

    def firmware_thrust(self, command: np.ndarray) -> np.ndarray:
        """N per motor (..., 4) this drone makes of a firmware loop's *uncapped* power-
        distribution commands ``command`` (..., 4), N per motor, on its battery: the
        firmware's motor stage (battery compensation, then the cap at full duty:
        ``control.battery_compensation``) and ``motor_cubic``.

        Without a cubic the drone is the firmware's: its thrust is the command while no
        motor is capped and none is below THRUST_MIN, and its motors reach full speed (the
        rotor model's ``max_thrust`` / 4, 0.144 N for the Crazyflie) at the duty where the
        firmware's curve gives that, below full duty on a battery above 3.3 V: the cap
        (attitude before thrust) applies there, as it does at full duty for the drone
        whose curve was fitted up to its battery (``calibration.VehicleFile.params``)."""
        vbat, cubic, freewheel, full, exact_below = self.motor_stage_args
        return compensated_thrust(command, vbat, cubic, full, exact_below, freewheel)

    @property
    def motor_stage_args(self) -> tuple[float, tuple[float, ...], float, float, float]:
        """(battery V, cubic c0..c3, freewheel drop V, duty of full speed, exact_below N):
        the arguments of ``battery_compensation.motor_stage`` that make ``firmware_thrust``.
        Without a cubic the firmware's own, whose compensation inverts it exactly up to full
        speed."""
        if self.motor_cubic is not None:
            return self.battery, tuple(self.motor_cubic), self.freewheel_drop, 1.0, 0.0
        top, full = self._full_speed
        return self.battery, FIRMWARE_CUBIC, 0.0, full, top

    @cached_property
    def _full_speed(self) -> tuple[float, float]:
        """(N per motor, duty): without ``motor_cubic``, the most one motor makes through
        the firmware's stage (its rotor model's full thrust, or full duty on the battery if
        that is less) and the duty it takes (1 or less); computed once per vehicle."""
        return full_speed(self.max_thrust / 4.0, self.battery)

    def firmware_ceiling(self, collective_capped: bool = True) -> float:
        """N: the most collective thrust a firmware loop gets of this drone on its battery,
        at most what its rotor model gives. ``collective_capped``: the loop's collective
        command stops at 65535 per motor (PID's position loop, an offboard attitude
        setpoint): 0.48 N for the Crazyflie above 3.08 V; otherwise (onboard Mellinger or
        Lee, whose thrust has no cap) the motors at full duty, the curve at the battery."""
        cubic = self.motor_cubic or FIRMWARE_CUBIC
        per_motor = compensated_ceiling(
            self.battery,
            cubic,
            collective_capped=collective_capped,
            freewheel=self.freewheel_drop,
        )
        return min(4.0 * per_motor, self.max_thrust)

    @property
    def firmware_max_thrust(self) -> float:
        """N: the collective thrust of a full firmware command, 65535 per motor (0.48 N for
        the Crazyflie on a battery above 3.08 V; ``firmware_ceiling``)."""
        return self.firmware_ceiling(collective_capped=True)

    @property
    def rotor_positions(self) -> np.ndarray:
        """(4, 3) rotor hub positions in the body frame, m (``rotor_height`` above the
        centre of mass)."""
        c, h = self.arm / np.sqrt(2.0), float(self.rotor_height)
        return np.array([[c, c, h], [c, -c, h], [-c, -c, h], [-c, c, h]])

    @property
    def max_thrust(self) -> float:
        """Collective thrust at full rotor speed, N."""
        return 4.0 * self.k_thrust * self.rotor_speed_max**2

    @property
    def max_acceleration(self) -> float:
        """Largest collective thrust per unit mass, m/s^2 (19.17 for the Crazyflie)."""
        return self.max_thrust / self.mass

    @property
    def hover_rotor_speed(self) -> float:
        """Rotor speed that holds the weight, rad/s."""
        return float(np.sqrt(self.mass * GRAVITY / (4.0 * self.k_thrust)))

    def allocation_matrix(self) -> np.ndarray:
        """(4, 4) A with [thrust, Mx, My, Mz] = A @ rotor thrusts."""
        r = self.rotor_positions
        k = self.k_moment / self.k_thrust
        return np.vstack([np.ones(4), r[:, 1], -r[:, 0], k * np.asarray(self.rotor_directions)])

    def with_changes(self, **changes: object) -> VehicleParams:
        """A copy with some fields changed (e.g. a mass error)."""
        return VehicleParams(**{**asdict(self), **changes})

    def vector(
        self, thrust_scale: np.ndarray | None = None, com_offset: np.ndarray | None = None
    ) -> np.ndarray:
        """The flat float64 layout the compiled dynamics use (see control._kernels), the
        rotors' thrust times ``thrust_scale`` (4,) and, with ``com_offset`` (2,) m, the
        centre of mass that far off the rotors' centre along body x and y (the rotors'
        positions the dynamics use shift by minus it; the controllers, like the real
        drone's, do not know it)."""
        s = np.ones(4) if thrust_scale is None else np.asarray(thrust_scale, dtype=float)
        r = self.rotor_positions
        if com_offset is not None:
            c = np.asarray(com_offset, dtype=float)
            if c.shape != (2,) or not np.all(np.isfinite(c)) or np.hypot(*c) >= self.arm:
                raise ControlError(
                    f"vehicle {self.name}: com_offset {com_offset!r}: expected (x, y) m "
                    f"inside the arm ({self.arm} m)"
                )
            r = r - np.array([c[0], c[1], 0.0])
        drag = 1.0 if self.drag else 0.0
        return np.concatenate(
            [
                [self.mass, GRAVITY, *self.inertia, self.k_thrust, self.k_moment],
                [self.motor_time_constant, self.rotor_speed_min, self.rotor_speed_max],
                np.asarray(self.body_drag) * drag,
                [self.rotor_drag[0] * drag, self.rotor_drag[2] * drag],
                r.ravel(),
                np.asarray(self.rotor_directions, dtype=float),
                s,
            ]
        )


CRAZYFLIE = VehicleParams()
"""The Crazyflie 2.0 the lab flies."""


def load_vehicle(path: str | Path) -> VehicleParams:
    """Read VehicleParams from a JSON object whose keys are the dataclass fields."""
    p = Path(path)
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise ControlError(f"{p}: cannot read vehicle parameters ({exc})") from None
    if not isinstance(doc, dict):
        raise ControlError(f"{p}: expected a JSON object of vehicle parameters")
    known = {f.name for f in fields(VehicleParams)}
    unknown = set(doc) - known
    if unknown:
        raise ControlError(
            f"{p}: unknown vehicle fields {sorted(unknown)} (known: {sorted(known)})"
        )
    for k in ("inertia", "rotor_directions", "rotor_drag", "body_drag", "motor_cubic"):
        if isinstance(doc.get(k), list):
            doc[k] = tuple(doc[k])
    try:
        return VehicleParams(**{"name": p.stem, **doc})
    except ControlError as exc:
        raise ControlError(f"{p}: {exc}") from None
