"""NanoBench's flight CSV (Ullah and Baca, arXiv 2603.09908, 2026; BSD 3-Clause): plain or
gzip, 100 Hz on the Vicon clock, with its ``_metadata.yaml`` beside it when present.

Columns (``../shared/flight-logs/README.md``): ``t`` Unix s; ``px py pz``, ``qx qy qz qw``,
``vx vy vz`` (Vicon); ``motor_motor_m1..m4`` duty; ``sp_ctrltarget_x/y/z`` position
setpoint; ``est_stateEstimate_*`` the on-board EKF; ``pwr_pm_vbat`` V (10 Hz, filled
forward); ``pid_controller_cmd_thrust`` the PID's command where logged. The controller is
the file name's ``mellinger_`` or ``pid_`` prefix. Six files without one are the same
recordings as prefixed files (TWINS: the same Vicon clock and the same samples over their
common time, checked in tests/control/test_flightlogs.py), five of them Mellinger flights:
those take their twin's controller. For any other file without a prefix the data says:
the PID's logged command is 0 over a whole flight only where the PID did not run
(Mellinger, the shared flights' other controller), and runs where it flew (``_controller``;
on the shared files it agrees with every twin's prefix). The metadata records which.
"""

from __future__ import annotations

import gzip
from pathlib import Path

import numpy as np
from quadlab.control.errors import FlightLogError
from quadlab.control.flightlogs.null_setpoint import null_setpoints
from quadlab.control.flightlogs.phases import detect_phases
from quadlab.control.flightlogs.record import FlightRecord, SignalInfo
from quadlab.control.flightlogs.repair import bad_rows, plan_repairs

REQUIRED = (
    "t",
    "px",
    "py",
    "pz",
    "qx",
    "qy",
    "qz",
    "qw",
    "vx",
    "vy",
    "vz",
    "motor_motor_m1",
    "motor_motor_m2",
    "motor_motor_m3",
    "motor_motor_m4",
    "sp_ctrltarget_x",
    "sp_ctrltarget_y",
    "sp_ctrltarget_z",
    "pwr_pm_vbat",
)
"""Columns a NanoBench flight must have (named when missing)."""
COMMAND = "pid_controller_cmd_thrust"
"""The PID's collective command (``controller.cmd_thrust``), where the flight logged it."""
ESTIMATE = tuple(f"est_stateEstimate_{a}" for a in ("x", "y", "z", "vx", "vy", "vz"))
GROUPS = (
    ("motor_", "motor"),
    ("sp_", "setpoint"),
    ("pwr_", "power"),
    ("imu_", "imu"),
    ("pid_", "pid_output"),
    ("est_stateEstimate_a", "estimator_acc"),
    ("est_", "estimator"),
    ("att_stateEstimate_q", "attitude_qw"),
    ("att_", "attitude"),
)
"""Column prefix -> the metadata's ``row_counts`` group (the samples each signal had before
the dataset resampled it onto the Vicon clock); the rest are Vicon's."""


def _open_text(path: Path):
    with open(path, "rb") as f:
        magic = f.read(2)
    return gzip.open(path, "rt") if magic == b"\x1f\x8b" else open(path, encoding="utf-8")


def _metadata(path: Path) -> dict:
    name = path.name
    for suffix in (".csv.gz", ".csv", ".gz"):
        if name.endswith(suffix):
            name = name[: -len(suffix)]
            break
    side = path.with_name(name + "_metadata.yaml")
    if not side.is_file():
        return {}
    import yaml

    try:
        doc = yaml.safe_load(side.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as exc:
        raise FlightLogError(f"{side}: cannot read the metadata ({exc})") from None
    return doc if isinstance(doc, dict) else {}


TWINS = {
    "B9_trefoil_fast_rep2": "mellinger_B9_trefoil_fast_rep1",
    "B9_trefoil_medium_rep1": "mellinger_B9_trefoil_medium_rep3",
    "B9_trefoil_medium_rep2": "mellinger_B9_trefoil_medium_rep2",
    "B9_trefoil_medium_rep3": "mellinger_B9_trefoil_medium_rep1",
    "B9_trefoil_slow_rep2": "mellinger_B9_trefoil_slow_rep1",
    "B9_trefoil_fast_rep3": "pid_B9_trefoil_fast_rep2",
}
"""Shared NanoBench files without a controller prefix that hold the same flight as a
prefixed file (its stem): they overlap it on the Vicon clock with identical positions and
setpoints. The flight-logs README infers PID for every unprefixed file; for these the
twin's prefix says otherwise (five are Mellinger flights)."""


def stem(path: str | Path) -> str:
    """A NanoBench file's name without ``.csv`` / ``.csv.gz``."""
    return Path(path).name.split(".csv")[0]


def recording(path: str | Path) -> str:
    """The name of the flight a NanoBench file holds: its stem, or for a file of ``TWINS``
    its prefixed twin's (two files of one flight give the same name)."""
    name = stem(path)
    return TWINS.get(name, name)


def repeats(paths: list[str | Path], besides: list[str | Path] = ()) -> dict[str, str]:
    """{path: why it is left out} for each of ``paths`` that holds a flight already given:
    by a file of ``besides`` (e.g. a held-out flight also trained on), or by another of
    ``paths`` (of two files of one flight the prefixed one is kept). Paths as given, str."""
    seen = {recording(p): str(p) for p in besides}
    kept: dict[str, str] = {}
    for p in sorted(paths, key=lambda p: stem(p) in TWINS):  # prefixed files first
        kept.setdefault(recording(p), str(p))
    out: dict[str, str] = {}
    for p in paths:
        name = recording(p)
        other = seen.get(name) or kept[name]
        if other != str(p):
            out[str(p)] = f"{p}: the same recording as {other} (left out, not counted twice)"
    return out


def _controller(path: Path, command: np.ndarray | None, airborne: np.ndarray) -> tuple[str, str]:
    """(controller, how it is known) of a NanoBench file: its name's prefix, its twin's
    (TWINS), else the PID's logged command over the airborne samples ``airborne`` (bool):
    the PID outputs at least its 20000 thrust floor while it flies, so a command that is 0
    over the whole airborne phase says the PID did not run, and the flight is the other
    controller the shared NanoBench flights use, Mellinger (every unprefixed shared file
    reads as its twin's prefix says, tests/control/test_flightlogs.py). Without that column
    the firmware's default PID, as the flight-logs README infers."""
    name = stem(path)
    twin = TWINS.get(name)
    if twin is not None:
        return twin.split("_", 1)[0], f"the same recording as {twin} (its prefix)"
    for ctl in ("mellinger", "pid", "lee", "brescianini"):
        if name.startswith(ctl + "_"):
            return ctl, "the file name's prefix"
    flown = None if command is None else command[airborne]
    if flown is not None and flown.size:
        if np.all(np.nan_to_num(flown) == 0.0):
            return "mellinger", (
                "inferred: no prefix, and the PID's logged command is 0 over the whole "
                "airborne phase (the PID did not run; Mellinger is the shared flights' other "
                "controller)"
            )
        return "pid", "inferred: no prefix, and the PID's logged command runs while airborne"
    return "pid", "inferred: no prefix, the firmware's default (flight-logs README)"


def read_nanobench(path: str | Path) -> FlightRecord:
    """A NanoBench flight as a FlightRecord; corrupt rows are trimmed or dropped, stated in
    its ``repairs``. FlightLogError names a missing column, an unreadable file or a flight
    with no airborne phase."""
    path = Path(path)
    try:
        with _open_text(path) as f:
            head = [h.strip() for h in f.readline().split(",")]
            data = np.loadtxt(f, delimiter=",", ndmin=2)
    except (OSError, UnicodeDecodeError, EOFError, gzip.BadGzipFile) as exc:
        raise FlightLogError(f"{path}: cannot read ({exc})") from None
    except ValueError as exc:
        raise FlightLogError(f"{path}: not a NanoBench CSV ({exc})") from None
    missing = [c for c in REQUIRED if c not in head]
    if missing:
        raise FlightLogError(f"{path}: missing column {missing[0]!r} (NanoBench needs {REQUIRED})")
    if data.shape[1] != len(head) or len(data) < 2:
        raise FlightLogError(f"{path}: {data.shape[1]} columns under a {len(head)}-column header")
    col = {k: data[:, i] for i, k in enumerate(head)}

    def block(*names: str) -> np.ndarray | None:
        if not all(n in col for n in names):
            return None
        return np.column_stack([col[n] for n in names])

    t = col["t"]
    pos = block("px", "py", "pz")
    duty = block(*(f"motor_motor_m{i}" for i in range(1, 5)))
    sp = block("sp_ctrltarget_x", "sp_ctrltarget_y", "sp_ctrltarget_z")
    checked = {k: col[k] for k in REQUIRED}
    keep, repairs = plan_repairs(len(t), bad_rows(t, checked, duty, sp, pos))
    if not keep.any():
        raise FlightLogError(f"{path}: no usable rows")
    meta = _metadata(path)
    counts = meta.get("row_counts", {}) if isinstance(meta.get("row_counts"), dict) else {}
    duration = float(t[-1] - t[0])
    signals = {}
    for k in head[1:]:
        group = next((g for p, g in GROUPS if k.startswith(p)), "vicon")
        n = counts.get(group)
        if isinstance(n, int) and duration > 0:
            signals[k] = SignalInfo(n / duration, n)
        else:
            signals[k] = SignalInfo.of(t[np.isfinite(col[k])])
    t, pos = t[keep], pos[keep]
    est = block(*ESTIMATE)
    rates = block("wx_vicon", "wy_vicon", "wz_vicon")
    cmd = col.get(COMMAND)
    cmd = None if cmd is None else cmd[keep]
    phases = detect_phases(t, pos[:, 2], str(path), duty[keep])
    air = next(p for p in phases if p.name == "airborne")
    controller, how = _controller(path, cmd, (t >= air.start) & (t <= air.end))
    meta = {**meta, "controller_source": how}
    nulls = null_setpoints(t, sp[keep], phases, cmd, controller)
    rec = FlightRecord(
        source=str(path),
        format="nanobench-csv",
        t=t,
        position=pos,
        velocity=block("vx", "vy", "vz")[keep],
        quaternion=block("qx", "qy", "qz", "qw")[keep],
        angular_velocity=None if rates is None else rates[keep],
        estimate_position=None if est is None else est[keep, :3],
        estimate_velocity=None if est is None else est[keep, 3:],
        setpoint_position=sp[keep],
        duty=duty[keep],
        vbat=col["pwr_pm_vbat"][keep],
        command_thrust=cmd,
        controller=controller,
        phases=phases,
        signals=signals,
        repairs=tuple(repairs),
        null_setpoints=nulls,
        metadata=meta,
    )
    return rec
