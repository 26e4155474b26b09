"""MINCO (Wang et al., T-RO 2022) for minimum snap: the degree-7 pieces through given joins
at given durations, and the adjoint that carries a gradient in the pieces' coefficients to
the joins and durations.

With the joins q_j (S - 1, 3) and durations T (S,) the unique minimum-snap trajectory that
starts and ends at rest solves the banded system M(T) c = B(q): per piece 8 real-time
coefficients c_n (powers of the time since the piece's start); rows: the start's
derivatives 0..3, at each join the position and the continuity of derivatives 0..6, the
end's derivatives 0..3. For a function J(c, T), with M^T lam = dJ/dc,

    dJ/dq_j = lam[row of join j],   dJ/dT_i = dJ/dT_i (explicit) - lam^T (dM/dT_i) c,

one banded LU factorisation and a solve each way (GCOPTER's evaluation; ``MincoSystem``;
compiled in ``_minco_kernel``).
"""

from __future__ import annotations

from dataclasses import dataclass
from math import factorial

import numpy as np
from quadlab.trajopt.basis import falling
from quadlab.trajopt.errors import TrajoptError
from quadlab.trajopt.spatiotemporal._minco_kernel import band_values, gbtrf, gbtrs, implicit_dT

DEGREE = 7
"""Degree of every piece: the Crazyflie's piece format (poly4d, 8 coefficients)."""


class MincoSystem:
    """M(T) of S pieces as (row, column, coefficient, power, piece) entries: the entry is
    coefficient x T[piece]^power (piece -1: a constant). Immutable after construction."""

    def __init__(self, pieces: int) -> None:
        if not (isinstance(pieces, int) and pieces >= 1):
            raise TrajoptError(f"MINCO needs an integer number of pieces >= 1, got {pieces!r}")
        S = self.pieces = pieces
        entries = [(k, k, float(factorial(k)), 0, -1) for k in range(4)]
        for j in range(S - 1):
            r = 4 + 8 * j
            entries += [(r, 8 * j + n, 1.0, n, j) for n in range(8)]
            for k in range(7):
                entries += [
                    (r + 1 + k, 8 * j + n, float(falling(n, k)), n - k, j) for n in range(k, 8)
                ]
                entries.append((r + 1 + k, 8 * (j + 1) + k, -float(factorial(k)), 0, -1))
        r = 8 * S - 4
        for k in range(4):
            entries += [
                (r + k, 8 * (S - 1) + n, float(falling(n, k)), n - k, S - 1) for n in range(k, 8)
            ]
        e = np.array(entries)
        self._rows, self._cols = e[:, 0].astype(int), e[:, 1].astype(int)
        self._coef, self._power, self._piece = e[:, 2], e[:, 3], e[:, 4].astype(int)
        self._lower = int(np.max(self._rows - self._cols))
        self._upper = int(np.max(self._cols - self._rows))
        self._join_rows = 4 + 8 * np.arange(S - 1)
        # the entries that vary with T, and where every entry sits in LAPACK's band layout
        var = (self._piece >= 0) & (self._power > 0)
        self._var_rows, self._var_cols, self._var_piece = (
            self._rows[var],
            self._cols[var],
            self._piece[var],
        )
        self._var_dcoef = self._coef[var] * self._power[var]
        self._var_dpower = (self._power[var] - 1).astype(np.int64)
        self._power_int = self._power.astype(np.int64)
        self._band_flat = np.ravel_multi_index(
            (self._lower + self._upper + self._rows - self._cols, self._cols),
            (2 * self._lower + self._upper + 1, 8 * S),
        )

    def kernel_arrays(self) -> tuple[tuple, tuple]:
        """(integer arrays and band widths, float arrays) of M(T)'s entries, in the order
        ``_lbfgs_kernel.evaluate`` takes them (mi, mk)."""
        i64 = np.int64
        mi = (
            self._power_int,
            self._piece.astype(i64),
            self._band_flat.astype(i64),
            self._join_rows.astype(i64),
            self._var_rows.astype(i64),
            self._var_cols.astype(i64),
            self._var_dpower,
            self._var_piece.astype(i64),
            self._lower,
            self._upper,
        )
        return mi, (np.ascontiguousarray(self._coef), np.ascontiguousarray(self._var_dcoef))

    def _values(self, T: np.ndarray) -> np.ndarray:
        Tp = np.concatenate([[1.0], T])[self._piece + 1]
        return self._coef * Tp**self._power

    def matrix(self, T: np.ndarray) -> np.ndarray:
        """(8S, 8S) M(T), dense (for tests)."""
        M = np.zeros((8 * self.pieces, 8 * self.pieces))
        M[self._rows, self._cols] = self._values(np.asarray(T, float))
        return M

    def rhs(self, start: np.ndarray, joins: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """(8S, 3) B(q): start and goal at rest, the joins' (S - 1, 3) positions."""
        B = np.zeros((8 * self.pieces, 3))
        B[0] = start
        B[self._join_rows] = joins
        B[8 * self.pieces - 4] = goal
        return B

    def factor(self, T: np.ndarray) -> MincoFactor:
        """M(T) factorised once (banded LU with partial pivoting, LAPACK's ``gbtf2``
        compiled: ``_minco_kernel``), for ``coefficients`` and ``adjoint`` at the same
        durations T (S,)."""
        T = np.ascontiguousarray(T, dtype=float)
        if T.shape != (self.pieces,):
            raise TrajoptError(f"MINCO: expected {self.pieces} durations, got shape {T.shape}")
        ab = np.empty((2 * self._lower + self._upper + 1, 8 * self.pieces))
        band_values(T, self._coef, self._power_int, self._piece, self._band_flat, ab)
        piv = np.empty(8 * self.pieces, dtype=np.int64)
        if gbtrf(ab, self._lower, self._upper, piv) != 0:
            raise TrajoptError(f"MINCO's system is singular at durations {T.tolist()}")
        return MincoFactor(T, ab, piv)

    def coefficients(
        self,
        T: np.ndarray,
        start: np.ndarray,
        joins: np.ndarray,
        goal: np.ndarray,
        factor: MincoFactor | None = None,
    ) -> np.ndarray:
        """(8S, 3) the minimum-snap coefficients through ``joins`` at durations ``T`` (S,)
        (``factor``: ``self.factor(T)`` when already computed)."""
        f = factor or self.factor(T)
        return self._solve(f, self.rhs(start, joins, goal), 0)

    def adjoint(
        self,
        T: np.ndarray,
        c: np.ndarray,
        grad_c: np.ndarray,
        factor: MincoFactor | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """(dJ/dq (S - 1, 3), the implicit part of dJ/dT (S,)) for dJ/dc ``grad_c`` (8S, 3)
        at the solution ``c`` of M(T) c = B(q) (``factor``: ``self.factor(T)``)."""
        T = np.ascontiguousarray(T, dtype=float)
        f = factor or self.factor(T)
        lam = self._solve(f, grad_c, 1)
        grad_T = np.empty(self.pieces)
        implicit_dT(
            T,
            lam,
            np.ascontiguousarray(c, dtype=float),
            self._var_rows,
            self._var_cols,
            self._var_dcoef,
            self._var_dpower,
            self._var_piece,
            grad_T,
        )
        return lam[self._join_rows], grad_T

    def _solve(self, f: MincoFactor, rhs: np.ndarray, trans: int) -> np.ndarray:
        x = np.array(rhs, dtype=float, order="C")  # a copy: solved in place
        if x.shape != (8 * self.pieces, 3):
            raise TrajoptError(f"MINCO: expected ({8 * self.pieces}, 3) values, got {x.shape}")
        gbtrs(f.lu, self._lower, self._upper, f.pivots, x, trans)
        return x


@dataclass(frozen=True, eq=False)
class MincoFactor:
    """M(T)'s banded LU factors (LAPACK ``gbtrf``'s layout and 0-based pivots) at durations
    T (S,)."""

    durations: np.ndarray
    lu: np.ndarray
    pivots: np.ndarray
