"""The calibrated vehicle file (``vehicle.json``): what ``quadlab calibrate`` fitted, read
back with every key checked.

Keys: ``mass`` (kg, > 0) and ``thrust_cubic`` (c0..c3, N per motor in the motor voltage,
v = vbat x duty / 65535 V less any ``freewheel_drop``, rising over [0, 4.2] V) are
required; ``freewheel_drop`` (V, in [0, 1.5]: the motors run at vbat d - (1 - d)
freewheel_drop on duty d; absent: 0, the firmware's structure), ``thrust_cubic_std`` (its
spread), ``battery_range`` ([low, high] V the fit's flights flew at), ``thrust_ratio``,
``thrust_spread`` (one flight's thrust against the curve, a standard deviation),
``identifiable``, ``fitted_on``, ``held_out`` and ``residuals`` are what the fit reports;
``motor_time_constant`` (s), ``rotor_drag_scale`` (a multiple of the default body's) and
``rotor_height`` (m, the rotor drag's moment arm above the centre of mass) what the body
fit adds (``body``, by equation error), ``inertia_scale`` what the replay
refinement adds (``refine``, which refits all three), and ``refined_std`` their spreads;
``estimate_error`` (m per axis) and ``estimate_error_time`` (s) the on-board estimate's
error (``estimator``); ``mellinger_mass_thrust`` (counts per N) the drone's
``ctrlMel.massThrust`` where the lab has set it (``quadlab calibrate`` prints the value
that makes this drone hover on its setpoint; absent: the firmware's default);
``tracking_scale`` (>= 1) how much larger the real flights' cross-track error was than
their replays' (``tracking``), flown by the scenario set; ``max_speed`` (m/s, in (0, 50])
the fastest the fit's flights flew, the speed up to which the model has been seen against
real flights (``VehicleParams.calibrated_speed``: a trajectory's summary says how far past
it the trajectory goes); ``motor_trim`` (a fraction in [0, 0.5)) the largest shortfall of
the weakest motor the fit's flights took off with (``trim``), flown by the scenario set.
A key outside these (a typo) or an impossible value is refused naming the key.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from quadlab.control.battery_compensation import (
    FULL_BATTERY,
    NOMINAL_BATTERY,
    compensated_thrust,
    motor_volts,
)
from quadlab.control.disturbances import check_estimate_error, check_estimate_error_time
from quadlab.control.errors import ControlError
from quadlab.control.scenarios import check_motor_trim, check_tracking_scale
from quadlab.control.vehicle import CRAZYFLIE, MAX_FREEWHEEL, VehicleParams, load_vehicle

FORMAT = "quadlab-vehicle-1"
REFINED_RANGES = {
    "motor_time_constant": (0.0, 0.5),
    "inertia_scale": (0.0, 10.0),
    "rotor_drag_scale": (-1e-12, 10.0),
    "rotor_height": (-CRAZYFLIE.arm, CRAZYFLIE.arm),
}
"""The body fit's and the replay refinement's keys (``calibration.body``,
``calibration.refine``) and their admissible (low, high]: the motor time constant in s,
inertia and rotor drag as multiples of the default body's, the rotor height in m (within
the default body's arm, as ``VehicleParams.rotor_height``)."""


@dataclass(frozen=True)
class VehicleFile:
    """A calibrated vehicle (SI units; see the module's docstring for the keys)."""

    mass: float
    thrust_cubic: tuple[float, float, float, float]
    thrust_cubic_std: tuple[float, ...] | None = None
    battery_range: tuple[float, float] | None = None
    thrust_ratio: float | None = None
    thrust_spread: float | None = None
    freewheel_drop: float | None = None
    identifiable: str = ""
    fitted_on: tuple[str, ...] = ()
    held_out: tuple[str, ...] = ()
    residuals: dict[str, Any] = field(default_factory=dict)
    motor_time_constant: float | None = None
    inertia_scale: float | None = None
    rotor_drag_scale: float | None = None
    rotor_height: float | None = None
    refined_std: dict[str, float] | None = None
    estimate_error: tuple[float, float, float] | None = None
    estimate_error_time: float | None = None
    mellinger_mass_thrust: float | None = None
    tracking_scale: float | None = None
    max_speed: float | None = None
    motor_trim: float | None = None
    format: str = FORMAT

    def thrust(self, v: np.ndarray) -> np.ndarray:
        """N per motor at the motor voltage v (V): vbat x duty / 65535, less the freewheel
        drop where the file has one (``motor_volts``)."""
        return np.polynomial.polynomial.polyval(np.asarray(v, dtype=float), self.thrust_cubic)

    def motor_volts(self, duty: np.ndarray, vbat: np.ndarray) -> np.ndarray:
        """V the motors run at on duty ``duty`` (0-65535) of a battery at ``vbat`` V
        (``battery_compensation.motor_volts`` with this file's ``freewheel_drop``)."""
        d = np.asarray(duty, dtype=float) / 65535.0
        return motor_volts(d, vbat, self.freewheel_drop or 0.0)

    def duty_thrust(self, duty: np.ndarray, vbat: np.ndarray) -> np.ndarray:
        """N per motor on duty ``duty`` (0-65535, any shape) of a battery at ``vbat`` V
        (broadcast): ``thrust`` of ``motor_volts``, the curve as a log's duty reads it
        (``flightlogs.trim.Thrust``)."""
        return self.thrust(self.motor_volts(duty, vbat))

    def rotor_thrust(self, command: np.ndarray, vbat: float) -> np.ndarray:
        """N per motor that this drone makes of the firmware's thrust commands ``command``
        (N per motor, the power distribution's output) on a battery at ``vbat`` V: the
        firmware's battery compensation (``motors.c``) turns a command into the motor
        voltage its own cubic says gives that thrust (none below THRUST_MIN; at most the
        battery's, full duty), and this drone's cubic turns that voltage into thrust."""
        return compensated_thrust(
            command, vbat, self.thrust_cubic, freewheel=self.freewheel_drop or 0.0
        )

    def max_thrust(self, vbat: float) -> float:
        """N: the four motors at full duty on a battery at ``vbat`` V."""
        return float(4.0 * self.thrust(vbat))

    @property
    def default_battery(self) -> float:
        """V a planning run assumes unless told: the least the calibration's flights flew
        at (``battery_range``' low end), else NOMINAL_BATTERY."""
        return self.battery_range[0] if self.battery_range else NOMINAL_BATTERY

    def body(self, base: VehicleParams = CRAZYFLIE) -> VehicleParams:
        """``base``'s rigid body with this mass, the fitted body parameters where it has
        them (``calibration.body`` and ``calibration.refine``: motor time constant (s),
        inertia and rotor drag as multiples of ``base``'s) and its Mellinger
        ``massThrust`` where set (a replay of this drone's flights then flies it too)."""
        changes: dict[str, Any] = {"mass": self.mass}
        if self.mellinger_mass_thrust is not None:  # the drone's firmware setting
            changes["mellinger_mass_thrust"] = self.mellinger_mass_thrust
        if self.motor_time_constant is not None:
            changes["motor_time_constant"] = self.motor_time_constant
        if self.inertia_scale is not None:
            changes["inertia"] = tuple(self.inertia_scale * np.asarray(base.inertia))
        if self.rotor_drag_scale is not None:
            changes["rotor_drag"] = tuple(self.rotor_drag_scale * np.asarray(base.rotor_drag))
        if self.rotor_height is not None:
            changes["rotor_height"] = self.rotor_height
        return base.with_changes(**changes)

    def params(
        self, battery: float | None = None, body: VehicleParams = CRAZYFLIE, name: str = ""
    ) -> VehicleParams:
        """The VehicleParams of this drone on a battery at ``battery`` V (default
        ``default_battery``): ``body``'s rigid body with this mass and any refined
        parameters (``body``), ``motor_cubic`` this thrust curve, the full-duty rotor
        speed that gives the curve's thrust at the battery's voltage, and ``max_speed`` as
        its ``calibrated_speed``."""
        vb = self.default_battery if battery is None else float(battery)
        full = float(self.thrust(vb))
        if not full > 0:
            raise ControlError(f"vehicle: the thrust curve gives no thrust at {vb:g} V")
        return self.body(body).with_changes(
            motor_cubic=tuple(self.thrust_cubic),
            battery=vb,
            freewheel_drop=self.freewheel_drop or 0.0,
            rotor_speed_max=float(np.sqrt(full / body.k_thrust)),
            calibrated_speed=self.max_speed,
            name=name or "calibrated",
        )

    def scenario_spreads(self) -> dict[str, float]:
        """The scenario set's ranges this calibration measured (``control.scenarios.
        ScenarioSpec`` fields): ``thrust_error``, twice the flights' thrust spread
        (``thrust_spread``: one flight's drone against the fitted curve, a standard
        deviation). Mass is not identifiable apart from thrust, so the thrust spread covers
        their ratio; the delay and noise are not fitted and keep the set's defaults. A
        fitted motor time constant (``calibration.body``, or the replay refinement's) sets
        its range, the fit +- twice its standard deviation (at least 5 ms either side);
        the on-board estimate's error fitted on the flights (``estimator``) is flown as
        ``estimate_error``, and the real flights' tracking
        error against their replays' (``tracking``) as ``tracking_scale``, and the
        largest motor trim the flights took off with (``trim``) as ``motor_trim``. Empty
        without any of these."""
        out: dict[str, Any] = {}
        if self.thrust_spread is not None:
            out["thrust_error"] = 2.0 * self.thrust_spread
        tau, std = self.motor_time_constant, (self.refined_std or {}).get("motor_time_constant")
        if tau is not None and std is not None:
            half = max(2.0 * std, 0.005)
            out["motor_time_constant"] = (max(tau - half, 0.005), min(tau + half, 0.5))
        if self.estimate_error is not None:
            out["estimate_error"] = tuple(self.estimate_error)
            if self.estimate_error_time is not None:
                out["estimate_error_time"] = self.estimate_error_time
        if self.tracking_scale is not None:
            out["tracking_scale"] = self.tracking_scale
        if self.motor_trim is not None:
            out["motor_trim"] = self.motor_trim
        return out

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}

    def write(self, path: str | Path) -> None:
        """The file as standard JSON: a figure that is not a number (a spread or a held-out
        mean with nothing to take it over) is written as null."""
        doc = _finite_or_none(self.as_dict())
        Path(path).write_text(json.dumps(doc, indent=1, allow_nan=False) + "\n", encoding="utf-8")


def _finite_or_none(x: Any) -> Any:
    """``x`` (JSON-ready values) with every non-finite float replaced by None."""
    if isinstance(x, float):
        return x if np.isfinite(x) else None
    if isinstance(x, dict):
        return {k: _finite_or_none(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite_or_none(v) for v in x]
    return x


def _numbers(v: Any, n: int | None, where: str) -> tuple[float, ...]:
    if not isinstance(v, list) or (n is not None and len(v) != n):
        want = f"a list of {n} numbers" if n else "a list of numbers"
        raise ControlError(f"{where}: expected {want}, got {v!r}")
    out = []
    for x in v:
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not np.isfinite(x):
            raise ControlError(f"{where}: expected finite numbers, got {v!r}")
        out.append(float(x))
    return tuple(out)


def _scalar(
    doc: dict, key: str, kw: dict, ok: Callable[[float], bool], expect: str, source: str
) -> None:
    """``kw[key]`` from ``doc[key]`` where present: one finite number for which ``ok``
    holds, else ControlError naming the file, the key and ``expect``."""

    def check(x: float, where: str) -> None:
        if not ok(x):
            raise ControlError(f"{where}: expected {expect}, got {x!r}")

    _checked(doc, key, kw, check, source)


def _checked(
    doc: dict, key: str, kw: dict, check: Callable[[float, str], None], source: str
) -> None:
    """``kw[key]`` from ``doc[key]`` where present: one finite number that ``check``
    (e.g. a ``check_*`` function shared with the scenario set) accepts, naming the file
    and key."""
    if doc.get(key) is None:
        return
    x = _numbers([doc[key]], 1, f"{source}: {key}")[0]
    check(x, f"{source}: {key}")
    kw[key] = x


def vehicle_from_dict(doc: Any, source: str = "<vehicle>") -> VehicleFile:
    """A VehicleFile from a JSON object, every key checked (ControlError naming it)."""
    if not isinstance(doc, dict):
        raise ControlError(f"{source}: expected a JSON object (mass, thrust_cubic, ...)")
    known = {f for f in VehicleFile.__dataclass_fields__}
    bad = sorted(set(doc) - known)
    if bad:
        raise ControlError(f"{source}: unknown key {bad[0]!r} (known: {sorted(known)})")
    for key in ("mass", "thrust_cubic"):
        if key not in doc:
            raise ControlError(f"{source}: missing key {key!r}")
    mass = doc["mass"]
    if (
        isinstance(mass, bool)
        or not isinstance(mass, (int, float))
        or not (np.isfinite(mass) and mass > 0)
    ):
        raise ControlError(f"{source}: mass: expected a number > 0 kg, got {mass!r}")
    cubic = _numbers(doc["thrust_cubic"], 4, f"{source}: thrust_cubic")
    v = np.linspace(0.0, FULL_BATTERY, 421)
    slope = np.polynomial.polynomial.polyval(v, np.polynomial.polynomial.polyder(cubic))
    if np.any(slope <= 0):
        raise ControlError(
            f"{source}: thrust_cubic: the thrust falls with duty near v = "
            f"{v[int(np.argmin(slope))]:.2f} V (it must rise over 0-{FULL_BATTERY:g} V)"
        )
    kw: dict[str, Any] = {"mass": float(mass), "thrust_cubic": cubic}
    if doc.get("thrust_cubic_std") is not None:
        kw["thrust_cubic_std"] = _numbers(
            doc["thrust_cubic_std"], None, f"{source}: thrust_cubic_std"
        )
    if doc.get("battery_range") is not None:
        lo, hi = _numbers(doc["battery_range"], 2, f"{source}: battery_range")
        if not 0 < lo <= hi <= 5.0:
            raise ControlError(
                f"{source}: battery_range: expected 0 < low <= high <= 5 V, got {[lo, hi]}"
            )
        kw["battery_range"] = (lo, hi)
    _scalar(
        doc,
        "freewheel_drop",
        kw,
        lambda x: 0 <= x <= MAX_FREEWHEEL,
        f"a voltage in [0, {MAX_FREEWHEEL:g}] V",
        source,
    )
    for key in ("thrust_ratio", "thrust_spread"):
        if doc.get(key) is not None:
            kw[key] = _numbers([doc[key]], 1, f"{source}: {key}")[0]
    if kw.get("thrust_spread", 0.0) < 0 or kw.get("thrust_spread", 0.0) >= 0.5:
        raise ControlError(
            f"{source}: thrust_spread: expected a fraction in [0, 0.5), got {kw['thrust_spread']!r}"
        )
    for key in ("identifiable", "format"):
        if key in doc:
            if not isinstance(doc[key], str):
                raise ControlError(f"{source}: {key}: expected text, got {doc[key]!r}")
            kw[key] = doc[key]
    for key in ("fitted_on", "held_out"):
        if key in doc:
            if not (isinstance(doc[key], list) and all(isinstance(x, str) for x in doc[key])):
                raise ControlError(f"{source}: {key}: expected a list of file names")
            kw[key] = tuple(doc[key])
    if "residuals" in doc:
        if not isinstance(doc["residuals"], dict):
            raise ControlError(f"{source}: residuals: expected a JSON object")
        kw["residuals"] = doc["residuals"]
    for key, (lo, hi) in REFINED_RANGES.items():
        _scalar(
            doc,
            key,
            kw,
            lambda x, lo=lo, hi=hi: lo < x <= hi,
            f"a number in ({lo:g}, {hi:g}]",
            source,
        )
    if doc.get("refined_std") is not None:
        std = doc["refined_std"]
        if not isinstance(std, dict) or set(std) - set(REFINED_RANGES):
            raise ControlError(
                f"{source}: refined_std: expected an object with keys among {sorted(REFINED_RANGES)}"
            )
        kw["refined_std"] = {
            k: _numbers([v], 1, f"{source}: refined_std.{k}")[0] for k, v in std.items()
        }
    if doc.get("estimate_error") is not None:
        e = _numbers(doc["estimate_error"], 3, f"{source}: estimate_error")
        check_estimate_error(e, f"{source}: estimate_error")
        kw["estimate_error"] = e
    _scalar(
        doc,
        "mellinger_mass_thrust",
        kw,
        lambda x: 1e4 <= x <= 1e6,
        "counts per N in [1e4, 1e6]",
        source,
    )
    _checked(doc, "estimate_error_time", kw, check_estimate_error_time, source)
    _checked(doc, "tracking_scale", kw, check_tracking_scale, source)
    _scalar(doc, "max_speed", kw, lambda x: 0 < x <= 50, "a speed in (0, 50] m/s", source)
    _checked(doc, "motor_trim", kw, check_motor_trim, source)
    return VehicleFile(**kw)


def vehicle_params(
    path: str | Path, battery: float | None = None
) -> tuple[VehicleParams, dict[str, float]]:
    """(VehicleParams, scenario spreads) of a vehicle file (``--vehicle``): a calibrated one
    (it has ``thrust_cubic``: ``VehicleFile.params`` at ``battery``, default its flights'
    least, and ``VehicleFile.scenario_spreads``) or a file of VehicleParams fields
    (``control.vehicle.load_vehicle``, ``battery`` replacing its own; no spreads). Every
    error names the file and the key."""
    p = Path(path)
    doc = _read_json(p)
    if isinstance(doc, dict) and ("thrust_cubic" in doc or doc.get("format") == FORMAT):
        veh = vehicle_from_dict(doc, str(p))
        try:
            return veh.params(battery, name=p.stem), veh.scenario_spreads()
        except ControlError as exc:
            raise ControlError(f"{p}: {exc}") from None
    body = load_vehicle(p)
    if battery is None:
        return body, {}
    try:
        return body.with_changes(battery=float(battery)), {}
    except ControlError as exc:
        raise ControlError(f"{p}: {exc}") from None


def read_vehicle(path: str | Path) -> VehicleFile:
    """A vehicle file (``vehicle_from_dict``), naming the file in every error."""
    p = Path(path)
    return vehicle_from_dict(_read_json(p), str(p))


def _read_json(p: Path) -> Any:
    """The JSON document of the vehicle file ``p`` (ControlError naming it if unreadable)."""
    try:
        return json.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ControlError(f"{p}: cannot read the vehicle file ({exc})") from None
