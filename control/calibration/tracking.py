"""How much farther off its path the real drone flies than the simulated one: the factor by
which a certificate scales each simulated flight's cross-track error.

Model: on every flight the real RMS cross-track error (each position's distance from the
nearest setpoint: how far off the path, not how far behind on it, the part of a tracking
error that costs clearance; ``control.cross_track``) is at most ``scale`` times the one the
simulation makes of the same flight (``control.replay``: the logged setpoints, the logged
battery and the logged estimate's error, the calibrated vehicle). The fit is the least
such factor on the training flights, at least 1: ``scale = max(1, max_i real_i / sim_i)``;
the held-out flights' ratios say whether it holds beyond them.
``ScenarioSpec.tracking_scale`` then flies it: each scenario's flight is judged with its
cross-track error that many times larger (``scenarios.judged_positions``), and the tracking
budget's gains and floor grow by it (``experiments.flight_ready``).

On the official split's training flights (NanoBench streams position setpoints without
feed-forward; 6-17 cm RMS cross-track) the ratios are 0.64-1.18, median 1.02; held out
0.58-1.68, median 1.02: the simulation is right on most flights, up to a fifth too good on
the fast helix and a quarter on the fast figure-8, and the linear ramp (a 3.1 V battery,
one motor at full duty on take-off) is 1.68. Needs the firmware bindings (the replay flies
the flight's firmware controller).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from quadlab.control.calibration.vehicle_file import VehicleFile
from quadlab.control.errors import ControlError
from quadlab.control.flightlogs.record import FlightRecord
from quadlab.control.worker_pool import worker_pool


@dataclass(frozen=True)
class TrackingFit:
    """The fitted tracking scale.

    Attributes:
        scale: >= 1, the least factor covering every training flight's real RMS
            cross-track error by its simulated one.
        train, held_out: flight name -> real / simulated RMS cross-track error.
        replay_train, replay_held_out: flight name -> the same replays' position RMSE
            against motion capture (m): the calibrated model's replay error, each side.
    """

    scale: float
    train: dict[str, float] = field(default_factory=dict)
    held_out: dict[str, float] = field(default_factory=dict)
    replay_train: dict[str, float] = field(default_factory=dict)
    replay_held_out: dict[str, float] = field(default_factory=dict)

    def covers_held_out(self) -> bool:
        """Whether the scale covers every held-out flight too (True without any)."""
        return all(r <= self.scale for r in self.held_out.values())

    def apply(self, vfile: VehicleFile) -> VehicleFile:
        """``vfile`` with ``tracking_scale`` and each flight's ratio in its residuals."""
        res = dict(vfile.residuals)
        res["tracking_ratio"] = {"train": self.train, "held_out": self.held_out}
        return replace(vfile, tracking_scale=self.scale, residuals=res)


def _replayed(args: tuple[FlightRecord, VehicleFile]) -> tuple[float, float]:
    """(real / simulated RMS cross-track error, position RMSE m) of one flight's replay."""
    from quadlab.control.replay import replay

    rec, vfile = args
    m = replay(rec, vehicle=vfile, estimate_error=True).metrics
    real, sim = m["cross_track_rms_real_m"], m["cross_track_rms_sim_m"]
    if not (np.isfinite(real) and np.isfinite(sim) and sim > 0) or m["diverged"]:
        raise ControlError(
            f"{rec.source}: its replay gives no cross-track error to compare (real {real}, "
            f"simulated {sim} m{', diverged' if m['diverged'] else ''})"
        )
    return float(real / sim), float(m["position_rmse_m"])


def _replays(
    vfile: VehicleFile, records: list[FlightRecord], processes: int
) -> tuple[dict[str, float], dict[str, float]]:
    """(flight name -> cross-track ratio, flight name -> position RMSE m) of every
    record's replay (``_replayed``) in ``processes`` worker processes; a flight's name is
    its file's stem, its path where an earlier file has that stem."""
    jobs = [(r, vfile) for r in records]
    if processes > 1 and len(jobs) > 1:
        with worker_pool(min(processes, len(jobs))) as pool:
            got = list(pool.map(_replayed, jobs))
    else:
        got = [_replayed(j) for j in jobs]
    ratios: dict[str, float] = {}
    rmse: dict[str, float] = {}
    for r, (q, e) in zip(records, got, strict=True):
        name = Path(r.source).name.split(".csv")[0]
        key = r.source if name in ratios else name  # two files of one name: the second's path
        ratios[key], rmse[key] = q, e
    return ratios, rmse


def tracking_ratios(
    vfile: VehicleFile, records: list[FlightRecord], processes: int = 2
) -> dict[str, float]:
    """Flight name (its file's stem; its path where an earlier file has that stem) -> real /
    simulated RMS cross-track error of its replay with ``vfile``, in ``processes`` worker
    processes."""
    return _replays(vfile, records, processes)[0]


def fit_tracking_scale(
    vfile: VehicleFile,
    train: list[FlightRecord],
    held_out: list[FlightRecord] = (),
    processes: int = 2,
) -> TrackingFit:
    """The module's fit on ``train``, judged on ``held_out``. ControlError without a
    training flight or without the firmware bindings (named with the install)."""
    from quadlab.control.firmware import firmware_module

    if not train:
        raise ControlError("tracking scale: expected at least one training flight")
    firmware_module()  # a clear error, naming the install, before any worker starts
    tr, tr_rmse = _replays(vfile, list(train), processes)
    ho, ho_rmse = _replays(vfile, list(held_out), processes) if held_out else ({}, {})
    return TrackingFit(max(1.0, max(tr.values())), tr, ho, tr_rmse, ho_rmse)


def summary(fit: TrackingFit) -> dict[str, Any]:
    """JSON-ready: the scale, each side's ratios and their largest, whether the scale
    covers the held-out flights, and each side's replay position RMSE (m: per flight, mean,
    most)."""

    def rmse(d: dict[str, float]) -> dict[str, Any]:
        v = list(d.values())
        return {
            "flights": d,
            "mean": float(np.mean(v)) if v else None,
            "max": max(v) if v else None,
        }

    return {
        "scale": fit.scale,
        "train": fit.train,
        "held_out": fit.held_out,
        "train_max": max(fit.train.values()) if fit.train else None,
        "held_out_max": max(fit.held_out.values()) if fit.held_out else None,
        "covers_held_out": fit.covers_held_out(),
        "replay_rmse": {"train": rmse(fit.replay_train), "held_out": rmse(fit.replay_held_out)},
    }
