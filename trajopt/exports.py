"""Exports for the lab: the exchange CSV and the Crazyflie high-level-commander format.

Crazyflie format (Crazyswarm's and cflib's ``Poly4D``): a header line, then one row per
piece: ``duration, x^0..x^7, y^0..y^7, z^0..z^7, yaw^0..yaw^7`` in ascending powers of the
time since the piece's start. The firmware keeps uncompressed pieces as 33 float32 values
(132 bytes, cflib's ``Poly4D.pack``) in a trajectory memory of 4096 bytes, so at most 31
pieces fit; longer trajectories are refused with that reason.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from quadlab.trajopt.errors import ExportError
from quadlab.trajopt.trajectory import PiecewisePolynomial

CSV_HEADER = "t,x,y,z,vx,vy,vz,ax,ay,az,jx,jy,jz,sx,sy,sz,yaw,yaw_rate"
CRAZYFLIE_MEMORY_BYTES = 4096
"""Size of the Crazyflie's trajectory memory (firmware default, as cflib reports it)."""
CRAZYFLIE_PIECE_BYTES = 132
"""One uncompressed piece: 8 float32 coefficients for x, y, z, yaw plus a float32 duration."""
CRAZYFLIE_MAX_PIECES = CRAZYFLIE_MEMORY_BYTES // CRAZYFLIE_PIECE_BYTES  # 31
CRAZYFLIE_DEGREE = 7


def write_csv(traj: PiecewisePolynomial, path: str | Path, rate: float = 100.0) -> int:
    """Write uniform samples at ``rate`` Hz (>= 100) from t = 0 to the end, ending at rest.

    Returns:
        Number of rows written.
    """
    if not rate >= 100.0:
        raise ExportError(f"the exchange CSV needs 100 Hz or more, got {rate}")
    s = traj.sample(rate)
    table = np.column_stack([s.t, s.pos, s.vel, s.acc, s.jerk, s.snap, s.yaw, s.yaw_rate])
    np.savetxt(path, table, delimiter=",", header=CSV_HEADER, comments="", fmt="%.9g")
    return len(table)


def read_csv(path: str | Path) -> np.ndarray:
    """(N, 18) table of an exchange CSV (checks the header)."""
    with open(path, encoding="utf-8") as f:
        header = f.readline().strip()
    if header != CSV_HEADER:
        raise ExportError(f"{path}: not an exchange CSV (header {header!r})")
    return np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def crazyflie_rows(traj: PiecewisePolynomial) -> np.ndarray:
    """(S, 33) rows of the Crazyflie format, refusing trajectories that do not fit."""
    if traj.degree > CRAZYFLIE_DEGREE:
        raise ExportError(f"degree {traj.degree} exceeds the Crazyflie's {CRAZYFLIE_DEGREE}")
    if traj.num_segments > CRAZYFLIE_MAX_PIECES:
        raise ExportError(
            f"{traj.num_segments} pieces do not fit the Crazyflie's trajectory memory "
            f"({CRAZYFLIE_MEMORY_BYTES} bytes, {CRAZYFLIE_PIECE_BYTES} bytes a piece: at most "
            f"{CRAZYFLIE_MAX_PIECES}); shortcut the path or fly minimum snap through fewer waypoints"
        )
    c = np.zeros((traj.num_segments, CRAZYFLIE_DEGREE + 1, 4))
    c[:, : traj.degree + 1, :] = traj.coeffs
    rows = np.column_stack([traj.durations] + [c[:, :, a] for a in range(4)])
    return rows


def crazyflie_header() -> str:
    """The header line: duration, then x^0..x^7, y^0.., z^0.., yaw^0.."""
    names = ["duration"] + [f"{a}^{n}" for a in ("x", "y", "z", "yaw") for n in range(8)]
    return ",".join(names)


def write_crazyflie(traj: PiecewisePolynomial, path: str | Path) -> int:
    """Write the Crazyflie format; returns the number of pieces."""
    rows = crazyflie_rows(traj)
    np.savetxt(path, rows, delimiter=",", header=crazyflie_header(), comments="", fmt="%.9g")
    return len(rows)


def read_crazyflie(path: str | Path) -> PiecewisePolynomial:
    """Read a Crazyflie-format file back into a PiecewisePolynomial."""
    rows = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    if rows.shape[1] != 33:
        raise ExportError(f"{path}: expected 33 columns, got {rows.shape[1]}")
    coeffs = np.stack([rows[:, 1 + 8 * a : 9 + 8 * a] for a in range(4)], axis=-1)
    return PiecewisePolynomial(np.concatenate([[0.0], np.cumsum(rows[:, 0])]), coeffs)
