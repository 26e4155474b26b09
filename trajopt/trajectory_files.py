"""Trajectory files: the exchange CSV, the Crazyflie piece file, and the record a file keeps.

Exchange CSV (quadlab's): a header ``t,x,y,z,vx,...,yaw,yaw_rate`` and uniform samples from
t = 0 (``write_csv``).

Crazyflie piece file (Crazyswarm's and cflib's ``Poly4D``, as uav_trajectories writes it):
a header line, then one row per piece: ``duration, x^0..x^7, y^0..y^7, z^0..z^7,
yaw^0..yaw^7`` in ascending powers of the time since the piece's start. The firmware keeps
uncompressed pieces as 33 float32 values (132 bytes, cflib's ``Poly4D.pack``) in a
trajectory memory of 4096 bytes, so at most 31 pieces fit (``crazyflie_rows`` refuses more).

Both readers take the variants the lab's tools write (``read_trajectory``): a header in any
case (``Duration`` as uav_trajectories' genTrajectory writes it, or ``duration``), behind
numpy.savetxt's ``# `` (uav_trajectories' ``uav_trajectory.py``), rows and header with a
trailing comma (Crazyswarm2's ``figure8.csv``), CRLF line ends, blank lines, and ``#``
comment lines above the header.

The record: what a file was made for, as a JSON object (quadlab writes the certificate of a
flight-ready trajectory: its scenario set, margin, vehicle, worst scenario and version). The
exchange CSV keeps it in a comment line above the header, ``# quadlab: {...}``; a Crazyflie
piece file, which the firmware's tools read as a bare table, keeps it in a JSON file beside
it (``record_path``: ``cf.csv`` -> ``cf.quadlab.json``). ``read_record`` reads either.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from quadlab.trajopt.errors import ExportError, ExportRefused
from quadlab.trajopt.trajectory import PiecewisePolynomial

CSV_HEADER = "t,x,y,z,vx,vy,vz,ax,ay,az,jx,jy,jz,sx,sy,sz,yaw,yaw_rate"
CRAZYFLIE_MEMORY_BYTES = 4096
"""Size of the Crazyflie's trajectory memory (firmware default, as cflib reports it)."""
CRAZYFLIE_PIECE_BYTES = 132
"""One uncompressed piece: 8 float32 coefficients for x, y, z, yaw plus a float32 duration."""
CRAZYFLIE_MAX_PIECES = CRAZYFLIE_MEMORY_BYTES // CRAZYFLIE_PIECE_BYTES  # 31
CRAZYFLIE_DEGREE = 7
RECORD_PREFIX = "# quadlab: "
"""The exchange CSV's record line starts with this; the JSON object follows."""


def write_csv(
    traj: PiecewisePolynomial,
    path: str | Path,
    rate: float = 100.0,
    record: dict[str, Any] | None = None,
) -> int:
    """Write uniform samples at ``rate`` Hz (>= 100) from t = 0 to the end, ending at rest,
    with ``record`` (a JSON-ready object) in a comment line above the header.

    Returns:
        Number of rows written.
    """
    if not rate >= 100.0:
        raise ExportError(f"the exchange CSV needs 100 Hz or more, got {rate}")
    s = traj.sample(rate)
    table = np.column_stack([s.t, s.pos, s.vel, s.acc, s.jerk, s.snap, s.yaw, s.yaw_rate])
    header = (
        CSV_HEADER if record is None else RECORD_PREFIX + _record_text(record) + "\n" + CSV_HEADER
    )
    np.savetxt(path, table, delimiter=",", header=header, comments="", fmt="%.9g")
    return len(table)


def read_csv(path: str | Path) -> np.ndarray:
    """(N, 18) table of an exchange CSV (checks the header and that every value is a finite
    number)."""
    lines = _Lines(Path(path))
    if _normal(lines.header) != CSV_HEADER:
        raise ExportError(f"{lines.path}: not an exchange CSV (header {lines.header!r})")
    return lines.table(len(CSV_HEADER.split(",")), "exchange CSV")


def crazyflie_rows(traj: PiecewisePolynomial) -> np.ndarray:
    """(S, 33) rows of the Crazyflie format, refusing trajectories that do not fit."""
    if traj.degree > CRAZYFLIE_DEGREE:
        raise ExportRefused(f"degree {traj.degree} exceeds the Crazyflie's {CRAZYFLIE_DEGREE}")
    if traj.num_segments > CRAZYFLIE_MAX_PIECES:
        raise ExportRefused(
            f"{traj.num_segments} pieces do not fit the Crazyflie's trajectory memory "
            f"({CRAZYFLIE_MEMORY_BYTES} bytes, {CRAZYFLIE_PIECE_BYTES} bytes a piece: at most "
            f"{CRAZYFLIE_MAX_PIECES}); shortcut the path or fly minimum snap through fewer waypoints"
        )
    c = np.zeros((traj.num_segments, CRAZYFLIE_DEGREE + 1, 4))
    c[:, : traj.degree + 1, :] = traj.coeffs
    return np.column_stack([traj.durations] + [c[:, :, a] for a in range(4)])


def crazyflie_header() -> str:
    """The header line: duration, then x^0..x^7, y^0.., z^0.., yaw^0.."""
    names = ["duration"] + [f"{a}^{n}" for a in ("x", "y", "z", "yaw") for n in range(8)]
    return ",".join(names)


def record_path(path: str | Path) -> Path:
    """The JSON file beside a Crazyflie piece file that holds its record."""
    return Path(path).with_suffix(".quadlab.json")


def write_crazyflie(
    traj: PiecewisePolynomial, path: str | Path, record: dict[str, Any] | None = None
) -> int:
    """Write the Crazyflie format (and ``record`` beside it, ``record_path``); returns the
    number of pieces."""
    rows = crazyflie_rows(traj)
    np.savetxt(path, rows, delimiter=",", header=crazyflie_header(), comments="", fmt="%.9g")
    if record is not None:
        record_path(path).write_text(_record_text(record) + "\n", encoding="utf-8")
    return len(rows)


def read_crazyflie(path: str | Path) -> PiecewisePolynomial:
    """Read a Crazyflie-format file back into a PiecewisePolynomial (rows checked: 33
    finite numbers, positive durations)."""
    return _pieces(_Lines(Path(path)))


def _pieces(lines: _Lines) -> PiecewisePolynomial:
    rows = lines.table(33, "Crazyflie piece file")
    bad = np.nonzero(rows[:, 0] <= 0)[0]
    if len(bad):
        k = int(bad[0])
        raise ExportError(
            f"{lines.path}: line {lines.rows[k][0]}: piece {k + 1} has duration "
            f"{rows[k, 0]:g} s (expected > 0)"
        )
    coeffs = np.stack([rows[:, 1 + 8 * a : 9 + 8 * a] for a in range(4)], axis=-1)
    return PiecewisePolynomial(np.concatenate([[0.0], np.cumsum(rows[:, 0])]), coeffs)


def from_samples(table: np.ndarray) -> PiecewisePolynomial:
    """The trajectory through exchange-CSV samples (N, 18) (``write_csv``'s columns): one
    quintic Hermite piece per sample interval, exact in position, velocity and acceleration
    at every sample (yaw: cubic Hermite in yaw and its rate)."""
    t = table[:, 0]
    if len(t) < 2 or t[0] != 0.0 or np.any(np.diff(t) <= 0):
        raise ExportError("exchange samples: times must start at 0 and increase strictly")
    h = np.diff(t)[:, None]
    pos, vel, acc = table[:, 1:4], table[:, 4:7], table[:, 7:10]
    p0, p1, v0, v1, a0, a1 = pos[:-1], pos[1:], vel[:-1], vel[1:], acc[:-1], acc[1:]
    c = np.zeros((len(h), 6, 4))
    c[:, 0, :3] = p0
    c[:, 1, :3] = v0
    c[:, 2, :3] = a0 / 2
    d = p1 - p0 - v0 * h - a0 * h**2 / 2
    e = v1 - v0 - a0 * h
    f = a1 - a0
    c[:, 3, :3] = (10 * d - 4 * e * h + f * h**2 / 2) / h**3
    c[:, 4, :3] = (-15 * d + 7 * e * h - f * h**2) / h**4
    c[:, 5, :3] = (6 * d - 3 * e * h + f * h**2 / 2) / h**5
    y, yr = table[:, 16], table[:, 17]
    hh = h[:, 0]
    c[:, 0, 3] = y[:-1]
    c[:, 1, 3] = yr[:-1]
    c[:, 2, 3] = (3 * (y[1:] - y[:-1]) - (2 * yr[:-1] + yr[1:]) * hh) / hh**2
    c[:, 3, 3] = (-2 * (y[1:] - y[:-1]) + (yr[:-1] + yr[1:]) * hh) / hh**3
    return PiecewisePolynomial(t, c)


def read_trajectory(path: str | Path) -> PiecewisePolynomial:
    """A trajectory file made elsewhere, told by its header: an exchange CSV (``write_csv``:
    through its samples, ``from_samples``) or a Crazyflie piece file (any of the variants in
    the module's docstring)."""
    return _trajectory(_Lines(Path(path)))


def read_trajectory_and_record(
    path: str | Path,
) -> tuple[PiecewisePolynomial, dict[str, Any] | None]:
    """``read_trajectory`` and ``read_record`` of one file, read once."""
    lines = _Lines(Path(path))
    return _trajectory(lines), _record(lines)


def _trajectory(lines: _Lines) -> PiecewisePolynomial:
    header = _normal(lines.header)
    if header == CSV_HEADER:
        table = lines.table(len(CSV_HEADER.split(",")), "exchange CSV")
        try:
            return from_samples(table)
        except ExportError as exc:  # the samples' times: name the file
            raise ExportError(f"{lines.path}: {exc}") from None
    if header == crazyflie_header().lower():
        return _pieces(lines)
    raise ExportError(
        f"{lines.path}: neither an exchange CSV (header {CSV_HEADER!r}) nor a Crazyflie piece "
        f"file (header {crazyflie_header()[:24]}...), got {lines.header[:40]!r}"
    )


def read_record(path: str | Path) -> dict[str, Any] | None:
    """The record a trajectory file keeps (the exchange CSV's ``# quadlab:`` line, or the
    JSON beside a Crazyflie piece file), or None when it keeps none."""
    return _record(_Lines(Path(path)))


def _record(lines: _Lines) -> dict[str, Any] | None:
    path = lines.path
    for line in lines.comments:
        if line.startswith(RECORD_PREFIX.strip()):
            return _parse_record(line[len(RECORD_PREFIX.strip()) :], str(path))
    side = record_path(path)
    if side != path and side.is_file():
        try:
            text = side.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise ExportError(f"{side}: cannot read ({exc})") from None
        return _parse_record(text, str(side))
    return None


def _record_text(record: dict[str, Any]) -> str:
    if not isinstance(record, dict):
        raise ExportError(f"a file's record must be a JSON object, got {type(record).__name__}")
    return json.dumps(record, sort_keys=True, allow_nan=False, default=float)


def _parse_record(text: str, source: str) -> dict[str, Any]:
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ExportError(f"{source}: the quadlab record is not JSON ({exc})") from None
    if not isinstance(doc, dict):
        raise ExportError(f"{source}: the quadlab record is not a JSON object")
    return doc


def _normal(header: str) -> str:
    """A header line as compared: no spaces, no trailing comma, lower case."""
    return header.replace(" ", "").rstrip(",").lower()


def _known(header: str) -> bool:
    """Whether a line is one of the two formats' headers (``_normal``)."""
    return _normal(header) in (CSV_HEADER, crazyflie_header().lower())


class _Lines:
    """A CSV file's lines: the comment lines above the header, the header, and the data rows
    with their line numbers (blank lines dropped, CRLF and trailing commas tolerated)."""

    def __init__(self, path: Path) -> None:
        try:
            text = path.read_text(encoding="utf-8-sig")
        except (OSError, UnicodeDecodeError) as exc:
            raise ExportError(f"{path}: cannot read ({exc})") from None
        self.path = path
        self.comments: list[str] = []
        self.header = ""
        self.rows: list[tuple[int, str]] = []
        for number, raw in enumerate(text.splitlines(), start=1):
            line = raw.strip()
            if not line:
                continue
            if not self.header and line.startswith("#") and not _known(line[1:]):
                self.comments.append(line)
            elif not self.header and line.startswith("#"):  # numpy.savetxt's "# " header
                self.header = line[1:].strip()
            elif not self.header:
                self.header = line
            else:
                self.rows.append((number, line.rstrip(",")))

    def table(self, columns: int, what: str) -> np.ndarray:
        """The data rows checked: ``columns`` finite numbers each."""
        if not self.rows:
            raise ExportError(f"{self.path}: no rows below the header")
        out = np.empty((len(self.rows), columns))
        for i, (number, line) in enumerate(self.rows):
            cells = line.split(",")
            if len(cells) != columns:
                raise ExportError(
                    f"{self.path}: line {number}: expected {columns} columns, got {len(cells)}"
                )
            try:
                out[i] = [float(c) for c in cells]
            except ValueError:
                raise ExportError(
                    f"{self.path}: line {number}: not a {what} row of numbers ({line[:40]!r})"
                ) from None
            bad = np.flatnonzero(~np.isfinite(out[i]))
            if len(bad):
                raise ExportError(
                    f"{self.path}: line {number}, column {bad[0] + 1} is not a finite number"
                )
        return out
