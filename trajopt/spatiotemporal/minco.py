"""MINCO (Wang et al., T-RO 2022) for minimum snap: the degree-7 pieces through given joins
at given durations, and the adjoint that carries a gradient in the pieces' coefficients to
the joins and durations.

With the joins q_j (S - 1, 3) and durations T (S,) the unique minimum-snap trajectory that
starts and ends at rest solves the banded system M(T) c = B(q): per piece 8 real-time
coefficients c_n (powers of the time since the piece's start); rows: the start's
derivatives 0..3, at each join the position and the continuity of derivatives 0..6, the
end's derivatives 0..3. For a function J(c, T), with M^T lam = dJ/dc,

    dJ/dq_j = lam[row of join j],   dJ/dT_i = dJ/dT_i (explicit) - lam^T (dM/dT_i) c,

one banded solve each way (GCOPTER's evaluation; ``MincoSystem``).
"""

from __future__ import annotations

from math import factorial

import numpy as np
from quadlab.trajopt.basis import falling
from quadlab.trajopt.errors import TrajoptError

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

    def _values(self, T: np.ndarray, derivative: bool = False) -> np.ndarray:
        Tp = np.where(self._piece >= 0, T[np.maximum(self._piece, 0)], 1.0)
        if derivative:
            return np.where(
                self._power > 0, self._coef * self._power * Tp ** (self._power - 1), 0.0
            )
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

    def _banded(self, T: np.ndarray, transpose: bool) -> tuple[tuple[int, int], np.ndarray]:
        lo, up = (self._upper, self._lower) if transpose else (self._lower, self._upper)
        r, c = (self._cols, self._rows) if transpose else (self._rows, self._cols)
        ab = np.zeros((lo + up + 1, 8 * self.pieces))
        ab[up + r - c, c] = self._values(T)
        return (lo, up), ab

    def coefficients(
        self, T: np.ndarray, start: np.ndarray, joins: np.ndarray, goal: np.ndarray
    ) -> np.ndarray:
        """(8S, 3) the minimum-snap coefficients through ``joins`` at durations ``T`` (S,)."""
        from scipy.linalg import solve_banded

        bands, ab = self._banded(np.asarray(T, float), False)
        return solve_banded(bands, ab, self.rhs(start, joins, goal), check_finite=False)

    def adjoint(
        self, T: np.ndarray, c: np.ndarray, grad_c: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(dJ/dq (S - 1, 3), the implicit part of dJ/dT (S,)) for dJ/dc ``grad_c`` (8S, 3)
        at the solution ``c`` of M(T) c = B(q)."""
        from scipy.linalg import solve_banded

        T = np.asarray(T, float)
        bands, ab = self._banded(T, True)
        lam = solve_banded(bands, ab, grad_c, check_finite=False)
        grad_q = lam[self._join_rows]
        dv = self._values(T, derivative=True)
        contrib = dv * np.einsum("ek,ek->e", lam[self._rows], c[self._cols])
        keep = self._piece >= 0
        grad_T = -np.bincount(self._piece[keep], contrib[keep], minlength=self.pieces)
        return grad_q, grad_T


def snap_cost_matrix(T):
    """(8, 8) casadi H(T) with c^T H c = integral_0^T (d^4 p / dt^4)^2 dt of one piece."""
    import casadi as ca

    H = ca.SX.zeros(8, 8)
    for a in range(4, 8):
        for b in range(4, 8):
            e = a + b - 7
            H[a, b] = falling(a, 4) * falling(b, 4) * T**e / e
    return H
