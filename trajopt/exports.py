"""The Crazyflie export: a trajectory refit into the Crazyflie's trajectory memory and
re-checked before it is written (the file formats are ``trajectory_files``).

``fit_crazyflie`` refits a longer trajectory into at most 31 degree-7 pieces (least squares
through it, continuous to the jerk, the ends held exactly) and reports the largest position
error; ``crazyflie_export`` re-checks the pieces against the margin and the limits.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from quadlab.maps import World
from quadlab.trajopt.basis import derivative_rows
from quadlab.trajopt.errors import ExportError, ExportRefused
from quadlab.trajopt.limits import DynamicLimits
from quadlab.trajopt.trajectory import PiecewisePolynomial
from quadlab.trajopt.trajectory_files import (
    CRAZYFLIE_DEGREE,
    CRAZYFLIE_MAX_PIECES,
    CRAZYFLIE_MEMORY_BYTES,
    CRAZYFLIE_PIECE_BYTES,
    write_crazyflie,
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
        ExportRefused: the best fit is farther than ``tolerance`` from the trajectory.
        ExportError: bad ``max_pieces`` or ``tolerance``.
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
        raise ExportRefused(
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
    record: dict | None = None,
) -> CrazyflieFit:
    """``fit_crazyflie`` with the result re-checked: the pieces keep ``margin`` (m) by the
    margin rule (``verify_trajectory``) and ``limits`` (``check_limits``); written to
    ``path`` (Crazyflie format, with ``record`` beside it) when given.

    Raises:
        ExportRefused: no fit within FIT_TOLERANCE, or the fitted pieces break the margin
            or a limit (nothing is written then).
    """
    from quadlab.trajopt.limits import check_limits
    from quadlab.trajopt.verify import verify_trajectory

    fit = fit_crazyflie(traj)
    check = verify_trajectory(world, fit.trajectory, margin)
    if not check.ok:
        raise ExportRefused(
            f"the Crazyflie pieces come within {check.min_clearance:.3f} m of an obstacle or "
            f"leave the room (margin {margin:g} m, fit error {fit.max_error:.4f} m)"
        )
    rep = check_limits(fit.trajectory, limits)
    if not rep.ok:
        raise ExportRefused(f"the Crazyflie pieces break a limit: {'; '.join(rep.violations)}")
    fit = replace(
        fit,
        checks={"min_clearance": check.min_clearance, "keeps_margin": True, "within_limits": True},
    )
    if path is not None:
        write_crazyflie(fit.trajectory, path, record)
    return fit
