"""Exports for the lab: the exchange CSV and the Crazyflie high-level-commander format.

Crazyflie format (Crazyswarm's and cflib's ``Poly4D``): a header line, then one row per
piece: ``duration, x^0..x^7, y^0..y^7, z^0..z^7, yaw^0..yaw^7`` in ascending powers of the
time since the piece's start. The firmware keeps uncompressed pieces as 33 float32 values
(132 bytes, cflib's ``Poly4D.pack``) in a trajectory memory of 4096 bytes, so at most 31
pieces fit. ``fit_crazyflie`` refits a longer trajectory into at most 31 degree-7 pieces
(least squares through it, continuous to the jerk, the ends held exactly) and reports the
largest position error; ``crazyflie_rows`` refuses what does not fit.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from quadlab.maps import World
from quadlab.trajopt.basis import derivative_rows
from quadlab.trajopt.errors import ExportError
from quadlab.trajopt.limits import DynamicLimits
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
    """(N, 18) table of an exchange CSV (checks the header and that every value is a finite
    number)."""
    path = Path(path)
    header = _header(path)
    if header != CSV_HEADER:
        raise ExportError(f"{path}: not an exchange CSV (header {header!r})")
    return _table(path, len(CSV_HEADER.split(",")), "exchange CSV")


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


def _header(path: Path) -> str:
    try:
        with open(path, encoding="utf-8") as f:
            return f.readline().strip()
    except (OSError, UnicodeDecodeError) as exc:
        raise ExportError(f"{path}: cannot read ({exc})") from None


def _table(path: Path, columns: int, what: str) -> np.ndarray:
    """The numeric rows below the header, checked: ``columns`` finite numbers each."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # an empty table: said below
            rows = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except ValueError as exc:
        raise ExportError(f"{path}: not a {what}: {exc}") from None
    if rows.size == 0:
        raise ExportError(f"{path}: no rows below the header")
    if rows.shape[1] != columns:
        raise ExportError(f"{path}: expected {columns} columns, got {rows.shape[1]}")
    bad = np.argwhere(~np.isfinite(rows))
    if len(bad):
        r, c = bad[0]
        raise ExportError(f"{path}: row {r + 2}, column {c + 1} is not a finite number")
    return rows


def read_crazyflie(path: str | Path) -> PiecewisePolynomial:
    """Read a Crazyflie-format file back into a PiecewisePolynomial (rows checked: 33
    finite numbers, positive durations)."""
    path = Path(path)
    rows = _table(path, 33, "Crazyflie piece file")
    bad = np.nonzero(rows[:, 0] <= 0)[0]
    if len(bad):
        raise ExportError(
            f"{path}: row {bad[0] + 2} has duration {rows[bad[0], 0]:g} s (expected > 0)"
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
    through its samples, ``from_samples``) or a Crazyflie piece file (Crazyswarm's header,
    any case)."""
    path = Path(path)
    header = _header(path)
    if header == CSV_HEADER:
        table = read_csv(path)
        try:
            return from_samples(table)
        except ExportError as exc:  # the samples' times: name the file
            raise ExportError(f"{path}: {exc}") from None
    if header.replace(" ", "").lower() == crazyflie_header().lower():
        return read_crazyflie(path)
    raise ExportError(
        f"{path}: neither an exchange CSV (header {CSV_HEADER!r}) nor a Crazyflie piece file "
        f"(header {crazyflie_header()[:24]}...), got {header[:40]!r}"
    )


FIT_TOLERANCE = 0.01
"""m: the largest position error a refit may have against the trajectory it replaces."""
FIT_CONTINUITY = 4
"""Derivatives (position to jerk) a refit keeps continuous at its breaks and equal to the
original's at both ends (the firmware's setpoint uses position to jerk)."""


@dataclass(frozen=True, eq=False)
class CrazyflieFit:
    """A trajectory as the Crazyflie can hold it.

    Attributes:
        trajectory: at most CRAZYFLIE_MAX_PIECES pieces of degree <= 7 (the input itself
            when it already fits).
        max_error: largest position distance from the input on a 1 kHz grid, m.
        refit: whether the pieces were refit (False: exported as they are).
    """

    trajectory: PiecewisePolynomial
    max_error: float
    refit: bool
    checks: dict = field(default_factory=dict)

    @property
    def pieces(self) -> int:
        """Number of pieces."""
        return self.trajectory.num_segments

    @property
    def bytes(self) -> int:
        """Bytes the pieces take in the trajectory memory (uncompressed)."""
        return self.pieces * CRAZYFLIE_PIECE_BYTES

    def as_dict(self) -> dict:
        """JSON-ready figures (pieces, bytes against the memory, error, refit)."""
        return {
            "pieces": self.pieces,
            "bytes": self.bytes,
            "memory_bytes": CRAZYFLIE_MEMORY_BYTES,
            "max_pieces": CRAZYFLIE_MAX_PIECES,
            "max_fit_error": self.max_error,
            "refit": self.refit,
            **self.checks,
        }


def _fit(traj: PiecewisePolynomial, breaks: np.ndarray, per_piece: int = 32) -> PiecewisePolynomial:
    """Least-squares degree-7 pieces on ``breaks`` through traj: position samples (and,
    lightly weighted, velocity and acceleration) matched, derivatives below FIT_CONTINUITY
    continuous at the breaks and equal to traj's at both ends (an equality-constrained
    least-squares problem solved through its KKT system, one for all four axes)."""
    deg, nc, r = CRAZYFLIE_DEGREE, CRAZYFLIE_DEGREE + 1, FIT_CONTINUITY
    h = np.diff(breaks)
    m = len(h)
    s = (np.arange(per_piece) + 0.5) / per_piece
    rows0 = [derivative_rows(deg, k, s) for k in range(3)]
    weights = (1.0, 0.1, 0.01)  # m, and s, s^2 on velocity and acceleration errors
    n = m * nc
    a_blocks, b_blocks = [], []
    for i in range(m):
        t = breaks[i] + s * h[i]
        for k in range(3):
            blk = np.zeros((per_piece, n))
            blk[:, i * nc : (i + 1) * nc] = weights[k] * rows0[k] / h[i] ** k
            a_blocks.append(blk)
            f = np.column_stack([traj.evaluate(t, k), traj.yaw(t, k)])
            b_blocks.append(weights[k] * f)
    a = np.vstack(a_blocks)
    b = np.vstack(b_blocks)
    e_rows, e_rhs = [], []
    for k in range(r):
        d0 = derivative_rows(deg, k, np.array([0.0]))[0]
        d1 = derivative_rows(deg, k, np.array([1.0]))[0]
        for i in range(m - 1):
            row = np.zeros(n)
            row[i * nc : (i + 1) * nc] = d1 / h[i] ** k
            row[(i + 1) * nc : (i + 2) * nc] = -d0 / h[i + 1] ** k
            e_rows.append(row)
            e_rhs.append(np.zeros(4))
        for i, sv, d in ((0, 0.0, d0), (m - 1, 1.0, d1)):
            row = np.zeros(n)
            row[i * nc : (i + 1) * nc] = d / h[i] ** k
            e_rows.append(row)
            tt = np.array([breaks[0] if sv == 0.0 else breaks[-1]])
            e_rhs.append(np.concatenate([traj.evaluate(tt, k)[0], np.atleast_1d(traj.yaw(tt, k))]))
    e = np.array(e_rows)
    kkt = np.block([[a.T @ a, e.T], [e, np.zeros((len(e), len(e)))]])
    rhs = np.vstack([a.T @ b, np.array(e_rhs)])
    sol = np.linalg.lstsq(kkt, rhs, rcond=None)[0][:n]
    q = sol.reshape(m, nc, 4)
    coeffs = q / (h[:, None, None] ** np.arange(nc)[None, :, None])
    return PiecewisePolynomial(breaks - breaks[0], coeffs)


def fit_crazyflie(
    traj: PiecewisePolynomial,
    max_pieces: int = CRAZYFLIE_MAX_PIECES,
    tolerance: float = FIT_TOLERANCE,
    iterations: int = 6,
) -> CrazyflieFit:
    """The trajectory in at most ``max_pieces`` degree-7 pieces within ``tolerance`` m.

    A trajectory that already fits is returned as it is. Otherwise the pieces are fit by
    least squares (``_fit``) on breaks placed by equidistribution: starting from uniform
    breaks, each round moves them so that every piece holds an equal share of the integral
    of the local error density (err_i / h_i^8)^(1/8) (the error of a degree-7 fit over a
    piece of length h grows as h^8 times the eighth derivative), and the best round is kept.

    Raises:
        ExportError: the best fit is farther than ``tolerance`` from the trajectory.
    """
    if not (isinstance(max_pieces, int) and 1 <= max_pieces <= CRAZYFLIE_MAX_PIECES):
        raise ExportError(
            f"max_pieces must be an integer in [1, {CRAZYFLIE_MAX_PIECES}], got {max_pieces}"
        )
    if not (np.isfinite(tolerance) and tolerance > 0):
        raise ExportError(f"tolerance must be > 0 m, got {tolerance}")
    if traj.degree <= CRAZYFLIE_DEGREE and traj.num_segments <= max_pieces:
        return CrazyflieFit(traj, 0.0, False)
    T = traj.duration
    breaks = np.linspace(0.0, T, max_pieces + 1)
    best: tuple[float, PiecewisePolynomial] | None = None
    grid = np.linspace(0.0, T, max(2, int(np.ceil(T * 1000)) + 1))
    want = traj.evaluate(grid)
    for _ in range(iterations):
        fit = _fit(traj, breaks)
        dev = np.linalg.norm(fit.evaluate(grid) - want, axis=1)
        err = float(dev.max())
        if best is None or err < best[0]:
            best = (err, fit)
        piece = np.clip(np.searchsorted(breaks, grid, side="right") - 1, 0, max_pieces - 1)
        local = np.zeros(max_pieces)
        np.maximum.at(local, piece, dev)
        h = np.diff(breaks)
        density = np.maximum(local, 1e-6 * tolerance) ** 0.125 / h  # per unit time
        cum = np.concatenate([[0.0], np.cumsum(density * h)])
        breaks = np.interp(np.linspace(0.0, cum[-1], max_pieces + 1), cum, breaks)
        breaks[0], breaks[-1] = 0.0, T
    err, fit = best
    if err > tolerance:
        raise ExportError(
            f"no {max_pieces} degree-{CRAZYFLIE_DEGREE} pieces stay within {tolerance:g} m of "
            f"the {T:.2f} s trajectory ({traj.num_segments} pieces): the best fit is off by "
            f"{err:.4f} m; fly it offboard or shorten it"
        )
    return CrazyflieFit(fit, err, True)


def crazyflie_export(
    traj: PiecewisePolynomial,
    world: World,
    margin: float,
    limits: DynamicLimits,
    path: str | Path | None = None,
) -> CrazyflieFit:
    """``fit_crazyflie`` with the result re-checked: the pieces keep ``margin`` (m) by the
    margin rule (``verify_trajectory``) and ``limits`` (``check_limits``); written to
    ``path`` (Crazyflie format) when given.

    Raises:
        ExportError: no fit within FIT_TOLERANCE, or the fitted pieces break the margin or
            a limit (nothing is written then).
    """
    from quadlab.trajopt.limits import check_limits
    from quadlab.trajopt.verify import verify_trajectory

    fit = fit_crazyflie(traj)
    check = verify_trajectory(world, fit.trajectory, margin)
    if not check.ok:
        raise ExportError(
            f"the Crazyflie pieces come within {check.min_clearance:.3f} m of an obstacle or "
            f"leave the room (margin {margin:g} m, fit error {fit.max_error:.4f} m)"
        )
    rep = check_limits(fit.trajectory, limits)
    if not rep.ok:
        raise ExportError(f"the Crazyflie pieces break a limit: {'; '.join(rep.violations)}")
    fit = replace(
        fit,
        checks={"min_clearance": check.min_clearance, "keeps_margin": True, "within_limits": True},
    )
    if path is not None:
        write_crazyflie(fit.trajectory, path)
    return fit
