"""Flight-log cost: reading a ~40 s log and calibrating the thrust curve, against the peers
in ../shared in the same run.

- NanoBench CSV (gzip, 100 Hz, 52 columns): ``control.flightlogs.read_log`` (columns,
  phases, repair checks) against the acceptance check's own reader (numpy.genfromtxt in
  ``../shared/flight-logs/score_replay.py``).
- The Crazyflie's micro-SD log: ``read_log`` against the firmware's own decoder
  (``tools/usdlog/cfusdlog.py``, read from the firmware source tarball in
  ../shared/crazyflie-firmware at run time; GPL-3.0, never copied).
- The replay of that NanoBench flight (``control.replay``, the calibrated vehicle, the
  controller warmed up on the take-off) against the firmware's controller alone ticked as
  often over the same window on a fixed state (the floor any replay through the firmware's
  own code pays).
- The thrust calibration on the official split's training flights (reading included), the
  body fit on them (``calibration.body``, the records read), and
  the tracking scale's replays of them (``calibration.tracking``, once: about 10 s).

Medians of --repeats; the machines are shared and noisy, so the ratios are what to read.

    python -m quadlab.experiments.benchmarks.bench_flightlogs [--repeats N]
"""

from __future__ import annotations

import argparse
import importlib.util
import tarfile
import tempfile
from pathlib import Path

from quadlab.experiments.benchmarks.timing import median_time

SHARED = Path(__file__).resolve().parents[2].parent / "shared"
LOGS = SHARED / "flight-logs"


def _load(path: Path, name: str):
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)  # type: ignore[union-attr]
    return mod


def _firmware_decoder(tmp: Path):
    tars = sorted((SHARED / "crazyflie-firmware").glob("crazyflie-firmware-*.tar.gz"))
    if not tars:
        return None
    with tarfile.open(tars[0]) as tf:
        member = next(m for m in tf.getmembers() if m.name.endswith("tools/usdlog/cfusdlog.py"))
        tf.extract(member, tmp, filter="data")
        return _load(tmp / member.name, "cfusdlog")


def _controller_alone(name: str, ticks: int) -> None:
    """The firmware's controller stepped ``ticks`` times at its own rate on a hover state."""
    import numpy as np
    from quadlab.control import CRAZYFLIE, State
    from quadlab.control.firmware import FirmwareController

    fc = FirmwareController(name, CRAZYFLIE)
    s = State.hover(np.array([0.0, 0.0, 1.0]), CRAZYFLIE.hover_rotor_speed).pack()
    fc.set_position(np.array([0.0, 0.0, 1.0]), 0.0)
    for k in range(ticks):
        if not fc.idle_at(k):
            fc.set_state(s)
            fc.step(k)


def main(argv: list[str] | None = None) -> None:
    from quadlab.control.calibration import fit_thrust, to_vehicle_file
    from quadlab.control.firmware import firmware_available
    from quadlab.control.flightlogs import read_log, read_usable
    from quadlab.control.flightlogs.splits import split
    from quadlab.control.replay import replay

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args(argv)
    nb = LOGS / "nanobench" / "mellinger_B9_trefoil_fast_rep3.csv.gz"  # 34.9 s
    usd = LOGS / "crazypad" / "motor" / "normal_E8_log00"  # 25.7 s
    score = _load(LOGS / "score_replay.py", "score_replay")
    read_log(nb)  # imports outside the timings
    rows = []
    ours = median_time(lambda: read_log(nb), args.repeats)
    peer = median_time(lambda: score.read_log(str(nb)), args.repeats)
    rows.append(("NanoBench CSV, 34.9 s", ours, "score_replay.read_log", peer))
    with tempfile.TemporaryDirectory() as tmp:
        dec = _firmware_decoder(Path(tmp))
        ours = median_time(lambda: read_log(usd), args.repeats)
        peer = median_time(lambda: dec.decode(str(usd)), args.repeats) if dec else float("nan")
        rows.append(("micro-SD log, 25.7 s", ours, "firmware cfusdlog.decode", peer))
    train, _ = split(LOGS / "nanobench")
    rec = read_log(nb)
    vehicle = to_vehicle_file(fit_thrust(read_usable(train)[0]))
    if firmware_available():
        res = replay(rec, vehicle=vehicle)
        ours = median_time(lambda: replay(rec, vehicle=vehicle), args.repeats)
        peer = median_time(lambda: _controller_alone(rec.controller, len(res.t)), args.repeats)
        span = res.window[1] - res.window[0]
        rows.append((f"replay, {span:.1f} s window", ours, "firmware controller alone", peer))

    def calibrate() -> None:
        fit_thrust(read_usable(train)[0])

    cal = median_time(calibrate, max(1, args.repeats // 3))
    track, recs = float("nan"), read_usable(train)[0]
    from quadlab.control.calibration.body import fit_body

    thrust = fit_thrust(recs)
    body = median_time(lambda: fit_body(recs, thrust), max(1, args.repeats // 3))
    if firmware_available():
        from quadlab.control.calibration.tracking import fit_tracking_scale

        track = median_time(lambda: fit_tracking_scale(vehicle, recs), 1)
    print(f"{'task':28s} {'quadlab s':>10s} {'peer':28s} {'peer s':>8s} {'ratio':>6s}")
    for task, a, name, b in rows:
        print(f"{task:28s} {a:10.4f} {name:28s} {b:8.4f} {a / b:6.2f}")
    print(
        f"{'thrust calibration, ' + str(len(train)) + ' flights':28s} {cal:10.3f} (reading included)"
    )
    print(f"{'body fit, ' + str(len(recs)) + ' flights':28s} {body:10.3f} (records read)")
    print(
        f"{'tracking scale, ' + str(len(recs)) + ' flights':28s} {track:10.3f} "
        "(a replay of each flight, 2 processes; once)"
    )


if __name__ == "__main__":
    main()
