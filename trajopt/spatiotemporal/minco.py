"""MINCO (Wang et al., T-RO 2022) for minimum snap: the degree-7 pieces through given joins
at given durations, as casadi expressions of both.

With the joins q_j (S - 1, 3) and durations T (S,) the unique minimum-snap trajectory that
starts and ends at rest solves the banded system M(T) c = B(q): per piece 8 real-time
coefficients c_n (powers of the time since the piece's start); rows: the start's
derivatives 0..3, at each join the position and the continuity of derivatives 0..6, the
end's derivatives 0..3. Everything is differentiable in (q, T), so casadi gives the exact
gradient of any function of the coefficients.
"""

from __future__ import annotations

from math import factorial

import numpy as np
from quadlab.trajopt.basis import falling

DEGREE = 7
"""Degree of every piece: the Crazyflie's piece format (poly4d, 8 coefficients)."""


def minco_system(T, S: int):
    """(8S, 8S) casadi SX M(T) of the minimum-snap conditions for S pieces (``T`` an SX
    column of S durations)."""
    import casadi as ca

    M = ca.SX.zeros(8 * S, 8 * S)
    for k in range(4):
        M[k, k] = factorial(k)
    for j in range(S - 1):
        r = 4 + 8 * j
        Tj = T[j]
        for n in range(8):
            M[r, 8 * j + n] = Tj**n
        for k in range(7):
            for n in range(k, 8):
                M[r + 1 + k, 8 * j + n] = falling(n, k) * Tj ** (n - k)
            M[r + 1 + k, 8 * (j + 1) + k] = -factorial(k)
    r = 8 * S - 4
    for k in range(4):
        for n in range(k, 8):
            M[r + k, 8 * (S - 1) + n] = falling(n, k) * T[S - 1] ** (n - k)
    return M


def minco_rhs(start: np.ndarray, joins, goal: np.ndarray, S: int):
    """(8S, 3) right-hand side B(q): start and goal at rest, the joins' positions."""
    import casadi as ca

    rows = [ca.DM(np.asarray(start, float)).T, ca.DM.zeros(3, 3)]
    for j in range(S - 1):
        rows += [joins[j, :], ca.DM.zeros(7, 3)]
    rows += [ca.DM(np.asarray(goal, float)).T, ca.DM.zeros(3, 3)]
    return ca.vertcat(*rows)


def snap_cost_matrix(T):
    """(8, 8) casadi H(T) with c^T H c = integral_0^T (d^4 p / dt^4)^2 dt of one piece."""
    import casadi as ca

    H = ca.SX.zeros(8, 8)
    for a in range(4, 8):
        for b in range(4, 8):
            e = a + b - 7
            H[a, b] = falling(a, 4) * falling(b, 4) * T**e / e
    return H
