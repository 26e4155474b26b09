"""The scenario set a flight-ready trajectory must survive, and its runner.

A scenario is one flight: a loop and controller (``loops.FlightSetup`` name), the direct
loop's rate, the offboard link's latency, and a true vehicle that differs from the one the
controllers believe (mass and thrust coefficient, motor time constant), with gusts and
motion-capture noise, seeded. ``ScenarioSpec`` states the ranges; ``scenarios()`` draws
from them: for every setup the nominal flight, each factor alone at both ends of its range,
and ``samples`` flights with every factor drawn at once (gusts and noise on). A trajectory
is flight-ready when every scenario completes, reaches the goal, keeps the margin from every
obstacle and stays inside the room (``certify``).

Latency acts on the offboard link only: the direct loop is the simulator's abstraction of
a controller on the drone (the report's controller diverges past about 15 ms of
measurement delay there, see tests/control/test_disturbances.py), and onboard the firmware
reads its IMU without delay.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
from quadlab.control.batch import simulate_batch
from quadlab.control.cross_track import cross_track
from quadlab.control.disturbances import (
    Disturbances,
    check_estimate_error,
    check_estimate_error_time,
)
from quadlab.control.errors import ControlError
from quadlab.control.flight_setup import FlightSetup, Link
from quadlab.control.vehicle import CRAZYFLIE, VehicleParams
from quadlab.maps import World

MAX_TRACKING_SCALE = 5.0
"""Largest tracking scale accepted anywhere: a model five times too good is no model."""


MAX_MOTOR_TRIM = 0.5
"""The largest weakest-motor shortfall accepted (a fraction of the four's mean)."""


def check_motor_trim(trim: object, where: str) -> None:
    """ControlError naming ``where`` unless ``trim`` is a number in [0, MAX_MOTOR_TRIM)
    (``ScenarioSpec.motor_trim``, the vehicle file's)."""
    ok = isinstance(trim, (int, float)) and not isinstance(trim, bool)
    if not (ok and np.isfinite(trim) and 0.0 <= trim < MAX_MOTOR_TRIM):
        raise ControlError(f"{where}: expected a fraction in [0, {MAX_MOTOR_TRIM:g}), got {trim!r}")


def trim_scales(trim: float) -> tuple[float, float, float, float]:
    """The four rotors' thrust, as multiples of the curve's, of a drone whose weakest motor
    makes ``trim`` (a fraction) less than the four's mean: rotor 1 (front left, the
    firmware's M4, the NanoBench drone's weakest) 1 - trim, the other three 1 + trim / 3
    (the four give the curve's total, as a flight's trim is measured:
    ``flightlogs.trim``). Level, all four then make the weakest's thrust at its full duty:
    the drone's ceiling is 1 - trim of the curve's. The scales act on each rotor's thrust
    coefficient, as the set's thrust error does (a propeller's shortfall: its drag torque is
    not scaled); a replay's trim scales the motor instead, thrust and torque together
    (``replay.replay(trim=True)``)."""
    return (1.0 - trim, 1.0 + trim / 3.0, 1.0 + trim / 3.0, 1.0 + trim / 3.0)


def check_tracking_scale(scale: object, where: str) -> None:
    """ControlError naming ``where`` unless ``scale`` is a number in [1, MAX_TRACKING_SCALE]
    (``ScenarioSpec.tracking_scale``, the vehicle file's)."""
    ok = isinstance(scale, (int, float)) and not isinstance(scale, bool)
    if not (ok and np.isfinite(scale) and 1.0 <= scale <= MAX_TRACKING_SCALE):
        raise ControlError(
            f"{where}: expected a number in [1, {MAX_TRACKING_SCALE:g}], got {scale!r}"
        )


def judged_positions(positions: np.ndarray, reference: np.ndarray, scale: float) -> np.ndarray:
    """(N, 3) m: the flown ``positions`` (N, 3) with their cross-track error against the
    reference path (``reference`` (M, 3), its densely sampled positions; ``cross_track``)
    scaled by ``scale`` (``ScenarioSpec.tracking_scale``): where the real drone would be
    if its path were ``scale`` times as far off the reference's as the simulated one."""
    if scale == 1.0:
        return positions
    return positions + (scale - 1.0) * cross_track(positions, reference)


@dataclass(frozen=True)
class Scenario:
    """One flight of the set (SI units; ``mass_error`` and ``thrust_error`` are fractions
    of the believed vehicle's, ``motor_time_constant`` the true vehicle's, s)."""

    setup: str = "report"
    rate: float = 500.0
    latency: float = 0.0
    mass_error: float = 0.0
    thrust_error: float = 0.0
    motor_time_constant: float = CRAZYFLIE.motor_time_constant
    gust_std: float = 0.0
    position_noise: float = 0.0
    estimate_error: tuple[float, float, float] = (0.0, 0.0, 0.0)
    estimate_error_time: float = 0.5
    motor_trim: float = 0.0
    seed: int = 0

    @property
    def label(self) -> str:
        """A short name: setup and what differs from nominal."""
        parts = [self.setup]
        if self.setup.startswith("direct") or ":" not in self.setup:
            parts.append(f"{self.rate:g} Hz")
        if self.latency:
            parts.append(f"link {self.latency * 1e3:.0f} ms")
        if self.mass_error:
            parts.append(f"mass {self.mass_error:+.1%}")
        if self.thrust_error:
            parts.append(f"thrust {self.thrust_error:+.1%}")
        if self.motor_time_constant != CRAZYFLIE.motor_time_constant:
            parts.append(f"motor {self.motor_time_constant * 1e3:.0f} ms")
        if self.motor_trim:
            parts.append(f"rotor 1 {-self.motor_trim:+.1%}")
        if self.gust_std or self.position_noise:
            parts.append(f"gusts {self.gust_std:g} m/s, noise {self.position_noise * 1e3:g} mm")
        if any(self.estimate_error):
            mm = "/".join(f"{x * 1e3:.0f}" for x in self.estimate_error)
            parts.append(f"estimate error {mm} mm over {self.estimate_error_time:g} s")
        return ", ".join(parts)

    def job(self, trajectory: Any, world: World, model: VehicleParams) -> dict[str, Any]:
        """The ``simulate_batch`` job of this scenario (contact radius 0: every flight has a
        clearance)."""
        setup = FlightSetup.parse(self.setup, Link(latency=self.latency))
        true = model.with_changes(motor_time_constant=self.motor_time_constant)
        dist = Disturbances(
            mass_error=self.mass_error,
            thrust_scale=tuple((1.0 + self.thrust_error) * k for k in trim_scales(self.motor_trim)),
            gust_std=self.gust_std,
            position_noise=self.position_noise,
            estimate_error=self.estimate_error,
            estimate_error_time=self.estimate_error_time,
            seed=self.seed,
        )
        return {
            "trajectory": trajectory,
            "world": world,
            "setup": setup,
            "vehicle": true,
            "model": model,
            "disturbances": dist,
            "rate": self.rate,
            "robot_radius": 0.0,
        }


LAB_LOOPS = ("onboard:mellinger", "offboard:report")
"""The lab's firmware loops the default set flies (when the firmware bindings are
installed): uploaded and tracked by Mellinger, or the report's controller offboard at
100 Hz with 15 ms latency. The firmware's Lee controller is left out: it has no position
integral (``ctrlLee.Kpos_I`` is 0), so with the set's +-5 % mass and thrust errors combined
it hovers up to 0.11 m off the goal, beyond the goal tolerance, on any trajectory
(tests/experiments/test_flight_ready.py); name ``onboard:lee`` to certify against it."""


def lab_loops() -> tuple[str, ...]:
    """LAB_LOOPS where the firmware bindings are installed, else none."""
    from quadlab.control.firmware import firmware_available

    return LAB_LOOPS if firmware_available() else ()


def default_setups() -> tuple[str, ...]:
    """The default scenario set's setups: the loops the lab flies. Quadlab's (the report's)
    controller in the direct loop and, where the firmware bindings are installed, the
    LAB_LOOPS. RotorPy's SE3Control (``rotorpy``) is named when wanted: it has no
    angular-rate feed-forward, so its attitude trails a turning thrust by kw/kR = 0.18 s
    times the body rate, about 0.028 s^3 times the jerk in position error at its gains; a
    trajectory it tracks within the margin is 1.5-1.7x as long as one the lab's loops do
    (test_maze 6.1 s against 3.9-4.3 s), and no drone of the lab's flies it."""
    return ("report", *lab_loops())


def parse_setups(text: str | None) -> tuple[str, ...]:
    """Setups from a comma-separated list of ``FlightSetup`` names (as ``--trackable-by``
    and ``--setups`` take them): ``default_setups()`` for None, none for 'none'."""
    if text is None:
        return default_setups()
    if text.strip().lower() == "none":
        return ()
    return tuple(n.strip() for n in text.split(",") if n.strip())


@dataclass(frozen=True)
class ScenarioSpec:
    """Ranges of the scenario set.

    Attributes:
        setups: ``loop:controller`` names (``report``, ``rotorpy``, ``onboard:mellinger``...;
            default ``default_setups()``, the lab's loops).
        rates: direct-loop rates, Hz (the lowest and highest are the extremes).
        max_latency: offboard link latency range [0, max], s.
        mass_error, thrust_error: fractional ranges +-, of the believed vehicle's.
        motor_time_constant: (low, high) of the true motor lag, s.
        gust_std: m/s; position_noise: m (in the drawn scenarios).
        motor_trim: the weakest motor's shortfall, a fraction in [0, 0.5) (``trim_scales``):
            flown alone once per setup and drawn in [0, it] on the setups whose attitude
            loop is the firmware's (onboard and offboard), whose integrators take up the
            torque a trim makes, as the real drone's did; not on the direct loop, whose
            attitude law (the report's) has no integral and would hold a trim as a
            steady tilt the drone does not have. None by default, a calibrated vehicle's
            its flights' largest (``calibration.trim``).
        estimate_error: (3,) m per axis, and estimate_error_time, s: the on-board estimate's
            slowly varying error (``Disturbances.estimate_error``), flown alone once per
            setup and in every drawn scenario; none by default, a calibrated vehicle's
            from its flights (``calibration.VehicleFile.scenario_spreads``).
        tracking_scale: >= 1, the factor by which the real drone's cross-track error may
            exceed the simulated one (``calibration.tracking``): every flight is judged
            with its cross-track error (its distance from the reference path) that many
            times larger (``judged_positions``); 1 by default, a calibrated vehicle's from
            its flights' replays.
        samples: drawn scenarios per setup; seed: their seed.
    """

    setups: tuple[str, ...] = field(default_factory=default_setups)
    rates: tuple[float, ...] = (100.0, 500.0)
    max_latency: float = 0.02
    mass_error: float = 0.05
    thrust_error: float = 0.05
    motor_time_constant: tuple[float, float] = (0.03, 0.08)
    gust_std: float = 0.3
    position_noise: float = 0.002
    estimate_error: tuple[float, float, float] = (0.0, 0.0, 0.0)
    estimate_error_time: float = 0.5
    tracking_scale: float = 1.0
    motor_trim: float = 0.0
    samples: int = 4
    seed: int = 0

    def __post_init__(self) -> None:
        for n in self.setups:
            FlightSetup.parse(n)  # names a loop and controller that exist
        if not self.setups:
            raise ControlError("scenarios.setups: expected at least one")
        if not self.rates or not all(np.isfinite(r) and 100 <= r <= 1000 for r in self.rates):
            raise ControlError(
                f"scenarios.rates: expected rates in [100, 1000] Hz, got {self.rates}"
            )
        lo, hi = self.motor_time_constant
        if not 0 < lo <= hi <= 0.5:
            raise ControlError("scenarios.motor_time_constant: expected 0 < low <= high <= 0.5 s")
        for f in ("max_latency", "mass_error", "thrust_error", "gust_std", "position_noise"):
            v = getattr(self, f)
            if not (np.isfinite(v) and 0 <= v < 1):
                raise ControlError(f"scenarios.{f}: expected a number in [0, 1), got {v}")
        if not (isinstance(self.samples, int) and self.samples >= 0):
            raise ControlError(f"scenarios.samples: expected an integer >= 0, got {self.samples}")
        check_estimate_error(self.estimate_error, "scenarios.estimate_error")
        check_estimate_error_time(self.estimate_error_time, "scenarios.estimate_error_time")
        check_tracking_scale(self.tracking_scale, "scenarios.tracking_scale")
        check_motor_trim(self.motor_trim, "scenarios.motor_trim")

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready fields (``from_dict`` reads them back)."""
        return {
            f.name: list(getattr(self, f.name))
            if isinstance(getattr(self, f.name), tuple)
            else getattr(self, f.name)
            for f in fields(self)
        }

    @classmethod
    def from_dict(cls, doc: Any, source: str = "<scenarios>") -> ScenarioSpec:
        """From a JSON object whose keys are the fields; a typo is named."""
        if not isinstance(doc, dict):
            raise ControlError(f"{source}: expected a JSON object of scenario ranges")
        known = {f.name for f in fields(cls)}
        bad = sorted(set(doc) - known)
        if bad:
            raise ControlError(f"{source}: unknown key {bad[0]!r} (known: {sorted(known)})")
        kw = {k: tuple(v) if isinstance(v, list) else v for k, v in doc.items()}
        try:
            return cls(**kw)
        except (TypeError, ValueError) as exc:
            raise ControlError(f"{source}: {exc}") from None
        except ControlError as exc:
            raise ControlError(f"{source}: {exc}") from None

    @classmethod
    def load(cls, path: str | Path) -> ScenarioSpec:
        """From a JSON file."""
        p = Path(path)
        try:
            doc = json.loads(p.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError) as exc:
            raise ControlError(f"{p}: cannot read the scenario set ({exc})") from None
        return cls.from_dict(doc, str(p))

    def scenarios(self) -> list[Scenario]:
        """Nominal, each factor alone at both ends, and ``samples`` drawn ones, per setup."""
        out = []
        rng = np.random.default_rng([self.seed, 7])
        lo, hi = self.motor_time_constant
        for s in self.setups:
            offboard = FlightSetup.parse(s).loop == "offboard"
            direct = FlightSetup.parse(s).loop == "direct"
            nominal = Scenario(s, rate=max(self.rates))
            out.append(nominal)
            ends = [
                {"mass_error": -self.mass_error},
                {"mass_error": self.mass_error},
                {"thrust_error": -self.thrust_error},
                {"thrust_error": self.thrust_error},
                {"motor_time_constant": lo},
                {"motor_time_constant": hi},
            ]
            if any(self.estimate_error):
                ends.append(
                    {
                        "estimate_error": self.estimate_error,
                        "estimate_error_time": self.estimate_error_time,
                    }
                )
            if self.motor_trim and not direct:
                ends.append({"motor_trim": self.motor_trim})
            if direct:
                ends.append({"rate": min(self.rates)})
            if offboard:
                ends.append({"latency": self.max_latency})
            # each distinct end once (a range whose ends coincide gives one scenario)
            out += [s for s in dict.fromkeys(_replace(nominal, e) for e in ends) if s != nominal]
            for k in range(self.samples):
                out.append(
                    Scenario(
                        s,
                        rate=float(rng.choice(self.rates)) if direct else max(self.rates),
                        latency=float(rng.uniform(0, self.max_latency)) if offboard else 0.0,
                        mass_error=float(rng.uniform(-self.mass_error, self.mass_error)),
                        thrust_error=float(rng.uniform(-self.thrust_error, self.thrust_error)),
                        motor_time_constant=float(rng.uniform(lo, hi)),
                        gust_std=self.gust_std,
                        position_noise=self.position_noise,
                        estimate_error=self.estimate_error,
                        estimate_error_time=self.estimate_error_time,
                        motor_trim=float(rng.uniform(0.0, self.motor_trim))
                        if self.motor_trim and not direct
                        else 0.0,  # (no draw: the set's stream stays as it was)
                        seed=self.seed * 1000 + k,
                    )
                )
        return out


def _replace(s: Scenario, changes: dict) -> Scenario:
    return Scenario(**{**{f.name: getattr(s, f.name) for f in fields(s)}, **changes})


NOT_UPLOADABLE = "not-uploadable"
"""The status of an onboard scenario whose trajectory the Crazyflie cannot hold (no refit
into its memory within the fit tolerance): not flown, failed, its ``reason`` says why."""


@dataclass(frozen=True, eq=False)
class ScenarioResult:
    """A scenario's flight: status, flight time (s, nan if none), exact flown clearance (m;
    nan if not flown), whether it stayed inside the room and reached the goal, the flown
    samples (``t`` (N,) s, ``positions`` (N, 3) m) for locating a shortfall, and why a
    scenario that could not be flown was not (``reason``, e.g. NOT_UPLOADABLE's)."""

    scenario: Scenario
    status: str
    flight_time: float
    min_clearance: float
    inside_room: bool
    reached_goal: bool
    t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    positions: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    reason: str = ""

    def keeps(self, margin: float) -> bool:
        """Completed, at the goal, inside the room and at least ``margin`` m from obstacles."""
        return (
            self.status == "completed"
            and self.reached_goal
            and self.inside_room
            and self.min_clearance >= margin
        )

    def shortfall(self, world: World, margin: float) -> np.ndarray:
        """(N,) m by which each flown sample misses the margin from the obstacles or lies
        outside the room (the larger; <= 0 where it keeps both)."""
        return _shortfall_at(world, margin, self.positions)

    def worst_time(self, world: World, margin: float) -> float:
        """s: when the flight came closest to missing the margin or the room (nan if not
        flown)."""
        if len(self.t) == 0:
            return float("nan")
        return float(self.t[int(np.argmax(self.shortfall(world, margin)))])


def _outside_room(world: World, p: np.ndarray) -> np.ndarray:
    """(N,) m each of the points (N, 3) lies outside the room (<= 0: inside)."""
    return np.max(np.maximum(world.lower - p, p - world.upper), axis=1)


def _shortfall_at(world: World, margin: float, p: np.ndarray) -> np.ndarray:
    """(N,) m by which each of the points (N, 3) misses ``margin`` from the obstacles or lies
    outside the room (the larger; <= 0 where it keeps both)."""
    outside = _outside_room(world, p)
    if len(world.obstacles) == 0:
        return outside
    return np.maximum(margin - np.asarray(world.clearance(p)), outside)


@dataclass(frozen=True, eq=False)
class Certificate:
    """Every scenario's result against the margin."""

    margin: float
    results: list[ScenarioResult] = field(default_factory=list)
    world: World | None = None
    spec: ScenarioSpec | None = None
    vehicle: VehicleParams | None = None

    @property
    def flight_ready(self) -> bool:
        """Whether every scenario keeps the margin inside the room and reaches the goal."""
        return bool(self.results) and all(r.keeps(self.margin) for r in self.results)

    @property
    def worst(self) -> ScenarioResult:
        """A failing scenario if any (the closest; one not flown first), else the one with
        the least clearance."""

        def key(r: ScenarioResult) -> tuple[bool, float]:
            c = r.min_clearance
            return r.keeps(self.margin), -np.inf if np.isnan(c) else c

        return min(self.results, key=key)

    def record(self) -> dict[str, Any]:
        """What a trajectory file certified by this records (JSON-ready): the verdict, the
        scenario set (``spec``, its setups first), the margin, the vehicle the set was
        flown with, the worst scenario and its clearance, and quadlab's version."""
        from quadlab.maps.version import quadlab_version

        w = self.worst
        vehicle = self.vehicle or CRAZYFLIE
        return {
            "flight_ready": self.flight_ready,
            "setups": None if self.spec is None else list(self.spec.setups),
            "scenario_set": None if self.spec is None else self.spec.as_dict(),
            "scenarios": len(self.results),
            "margin": self.margin,
            "vehicle": {
                "name": vehicle.name,
                "mass": vehicle.mass,
                "battery": vehicle.battery,
                "motor_cubic": None if vehicle.motor_cubic is None else list(vehicle.motor_cubic),
            },
            "map": None if self.world is None else self.world.name,
            "worst": {
                "scenario": w.scenario.label,
                "status": w.status,
                "min_clearance": None if np.isnan(w.min_clearance) else w.min_clearance,
                "reason": w.reason,
            },
            "quadlab": quadlab_version(),
        }

    def worst_slack(self) -> float:
        """m: the least any flown sample of any scenario keeps beyond the margin from the
        obstacles and inside the room (negative: the most one missed either by)."""
        if self.world is None:
            raise ControlError("the certificate has no world to measure shortfalls in")
        flown = [r.positions for r in self.results if len(r.positions)]
        if not flown:
            return float("-inf")
        return -float(np.max(_shortfall_at(self.world, self.margin, np.concatenate(flown))))

    def piece_shortfall(
        self, trajectory: Any, setup: str | None = None, spacing: float = 0.002
    ) -> np.ndarray:
        """(S,) m: for each piece of ``trajectory`` (a PiecewisePolynomial) the most any
        flown sample whose nearest reference point (the reference sampled every ``spacing``
        s) lies on it misses the margin or the room by (``ScenarioResult.shortfall``;
        <= 0: kept), over the scenarios of ``setup`` (a ``Scenario.setup`` name) or all."""
        if self.world is None:
            raise ControlError("the certificate has no world to measure shortfalls in")
        world = self.world
        chosen = [r for r in self.results if setup is None or r.scenario.setup == setup]
        return self._per_piece(
            trajectory, spacing, lambda r, d, ref: r.shortfall(world, self.margin), chosen
        )

    def piece_deviation(
        self, trajectory: Any, setup: str | None = None, spacing: float = 0.002
    ) -> np.ndarray:
        """(S,) m: for each piece the largest distance of a flown sample from its nearest
        reference point on that piece (the cross-track error; along-track lag does not
        count), over the scenarios of ``setup`` (a ``Scenario.setup`` name) or all."""
        chosen = [r for r in self.results if setup is None or r.scenario.setup == setup]
        return self._per_piece(trajectory, spacing, lambda r, d, ref: d, chosen)

    def piece_need(self, trajectory: Any, spacing: float = 0.002) -> np.ndarray:
        """(S,) m: for each piece, the error the flights made toward the room's walls where
        they left the room: over the flown samples outside it, the distance outside plus
        the distance from the room's nearest wall of the sample's nearest reference point,
        attributed to that point's piece; -inf where no sample left the room. A budget of
        that much on the piece keeps those flights inside the room at the same error: after
        a fast arrival the reference decelerates into the goal with room to the wall behind
        it, and the overshoot needs budget for that room and the distance outside both
        (where a flight misses an obstacle's margin the reference keeps its budget from the
        corridor's face there, and the shortfall alone is the extra the piece needs)."""
        if self.world is None:
            raise ControlError("the certificate has no world to measure shortfalls in")
        world = self.world

        def need(r: ScenarioResult, d: np.ndarray, ref: np.ndarray) -> np.ndarray:
            outside = _outside_room(world, r.positions)
            room = np.min(np.minimum(ref - world.lower, world.upper - ref), axis=1)
            return np.where(outside > 0, outside + np.maximum(room, 0.0), -np.inf)

        return self._per_piece(trajectory, spacing, need, self.results)

    @staticmethod
    def _per_piece(trajectory: Any, spacing: float, value: Any, results: list) -> np.ndarray:
        """(S,) the per-piece maximum of ``value(result, distance, reference point)`` (each
        (N,) / (N, 3) per flown sample) over the flown samples of ``results``, each sample
        on the piece of its nearest reference point (the reference sampled every
        ``spacing`` s); -inf where none."""
        from scipy.spatial import cKDTree

        breaks = np.asarray(trajectory.breaks)
        ts = np.linspace(0.0, breaks[-1], max(2, int(breaks[-1] / spacing) + 1))
        ref = np.asarray(trajectory.evaluate(ts))[:, :3]
        tree = cKDTree(ref)
        out = np.full(len(breaks) - 1, -np.inf)
        for r in results:
            if len(r.positions) == 0:
                continue
            d, k = tree.query(r.positions)
            piece = np.clip(np.searchsorted(breaks, ts[k], side="right") - 1, 0, len(out) - 1)
            np.maximum.at(out, piece, value(r, d, ref[k]))
        return out

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready: verdict, worst scenario and every row."""

        def row(r: ScenarioResult) -> dict[str, Any]:
            return {
                "scenario": r.scenario.label,
                "worst_time": None if self.world is None else r.worst_time(self.world, self.margin),
                "status": r.status,
                "flight_time": r.flight_time,
                "min_clearance": r.min_clearance,
                "inside_room": r.inside_room,
                "reached_goal": r.reached_goal,
                "keeps_margin": r.keeps(self.margin),
                "reason": r.reason,
            }

        return {
            "flight_ready": self.flight_ready,
            "margin": self.margin,
            "scenarios": len(self.results),
            "worst": row(self.worst),
            "rows": [row(r) for r in self.results],
        }


def certify(
    trajectory: Any,
    world: World,
    spec: ScenarioSpec | None = None,
    margin: float = 0.25,
    *,
    model: VehicleParams = CRAZYFLIE,
    processes: int = 2,
    goal: np.ndarray | None = None,
) -> Certificate:
    """Fly ``trajectory`` in every scenario of ``spec`` (default ``ScenarioSpec()``) in
    ``processes`` worker processes; returns the Certificate, its results in the order of
    ``ScenarioSpec.scenarios`` (the nominal flight of the first setup first). A flight reaches the goal when
    it settles within GOAL_TOLERANCE of the trajectory's end and, where ``goal`` (3,) m is
    given (the goal asked for, when the trajectory ends beside it), ends within
    GOAL_TOLERANCE of that too."""
    from quadlab.control.simulator import GOAL_TOLERANCE

    if not (np.isfinite(margin) and margin >= 0):
        raise ControlError(f"margin must be >= 0 m, got {margin}")
    g = None if goal is None else np.asarray(goal, dtype=float)
    if g is not None and (g.shape != (3,) or not np.all(np.isfinite(g))):
        raise ControlError(f"goal must be 3 finite numbers (m), got {np.asarray(goal).tolist()}")
    spec = spec or ScenarioSpec()
    scen = spec.scenarios()
    uploaded, refused = _upload(trajectory, scen)

    def onboard(s: Scenario) -> bool:
        return FlightSetup.parse(s.setup).loop == "onboard"

    flown = [s for s in scen if not (refused and onboard(s))]
    jobs = [s.job(uploaded if onboard(s) else trajectory, world, model) for s in flown]
    ticks = _horizon(trajectory) * sum(_tick_rate(s) for s in flown)
    logs = iter(simulate_batch(jobs, processes=processes if ticks > PARALLEL_TICKS else 1))

    def reached(log: Any) -> bool:
        if g is None or not len(log.positions):
            return bool(log.reached_goal)
        return bool(log.reached_goal) and bool(
            np.linalg.norm(log.positions[-1] - g) <= GOAL_TOLERANCE
        )

    def result(s: Scenario) -> ScenarioResult:
        if refused and onboard(s):
            return ScenarioResult(s, NOT_UPLOADABLE, np.nan, np.nan, True, False, reason=refused)
        log = next(logs)
        flown, clearance = log.positions, log.min_clearance
        if spec.tracking_scale != 1.0 and len(flown):
            flown = judged_positions(flown, log.reference[:, 0:3], spec.tracking_scale)
            clearance = min(clearance, world.path_clearance(flown)) if len(flown) > 1 else clearance
        return ScenarioResult(
            s,
            log.status,
            log.flight_time,
            clearance,
            bool(np.all(world.contains(flown))),
            reached(log),
            log.t,
            flown,
        )

    results = [result(s) for s in scen]
    return Certificate(margin, results, world, spec, model)


PARALLEL_TICKS = 100_000
"""A certificate's flights go to worker processes only when they tick more than this in
all (about 0.2 s of compiled flying at 2 us a tick): two workers cost about 0.05 s to start
and stop, and on this 2-core machine run the flights about 1.3x, not 2x, as fast as one
process. The report controller's 12 flights on a lab leg (32 000 ticks) took 0.10 s in
one process and 0.14 s in two; the default set's 35 (154 000) 0.6-0.7 s and 0.5 s."""


def _horizon(trajectory: Any) -> float:
    """s a scenario's flight of ``trajectory`` lasts: the trajectory and the simulator's
    SETTLE_TIME (the same for every scenario of a certificate)."""
    from quadlab.control.simulator import SETTLE_TIME, flight_horizon

    return flight_horizon(trajectory, None, SETTLE_TIME, 0.0)


def _tick_rate(scenario: Scenario) -> float:
    """Hz: the control ticks a second of ``scenario``'s flight takes, 1 kHz in a firmware
    loop, the scenario's rate in the direct one."""
    from quadlab.control.firmware import FIRMWARE_RATE

    direct = FlightSetup.parse(scenario.setup).loop == "direct"
    return scenario.rate if direct else FIRMWARE_RATE


def _upload(trajectory: Any, scenarios: list[Scenario]) -> tuple[Any, str]:
    """(what the onboard scenarios fly, why they cannot): the trajectory as the Crazyflie
    holds it (``trajopt.exports.fit_crazyflie``: refit once here, not once per scenario)
    and '', or the trajectory and the refusal when no refit fits its memory. The refusal is
    the trajectory's, so the other loops still fly and the certificate names it."""
    from quadlab.trajopt import ExportRefused, PiecewisePolynomial
    from quadlab.trajopt.exports import fit_crazyflie

    if not isinstance(trajectory, PiecewisePolynomial) or not any(
        FlightSetup.parse(s.setup).loop == "onboard" for s in scenarios
    ):
        return trajectory, ""
    try:
        return fit_crazyflie(trajectory).trajectory, ""
    except ExportRefused as exc:
        return trajectory, f"cannot be uploaded: {exc}"
