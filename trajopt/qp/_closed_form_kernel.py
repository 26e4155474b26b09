"""The compiled core of the closed-form backend (numba, cached): block elimination in the
free endpoint derivatives, linear in the number of segments.

Segment i of duration T has cost ``e^T H e`` in its real endpoint derivatives
``e = [p^(k)(0), k < r; p^(k)(T), k < r]`` with ``H[p, q] = hd[p, q] T^(1 - 2r + p%r + q%r)``
(``hd``: the normalised Hessian). Knot j's free derivatives u_j (orders 1..r-1, per axis)
couple only to knots j -1 and j + 1, so the normal equations are block tridiagonal with
(r - 1) x (r - 1) blocks shared by the three axes: solved by one forward elimination and
one back substitution. Since H[:, r] = -H[:, 0] (a constant offset has no r-th derivative),
positions enter only through differences, which keeps far-from-origin waypoints exact.

The optimal cost is the quadrature of the solved pieces' squared r-th derivative (``_cost``),
not the identity J = f^T H_ff f - u^T y, which cancels.

The body is generic in r; one small compiled entry per r passes r as a constant so that
LLVM unrolls the block loops (twice as fast as a runtime r), and compiles in that order's
constant matrices (the normalised Hessian, the inverse endpoint matrix, the Gauss nodes and
weights, from ``trajopt.basis``), so a call passes only the problem's own arrays and the
outputs to fill: at ten segments the call's fixed cost is as large as its arithmetic.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from quadlab.maps._kernel_cache import refresh_cache
from quadlab.trajopt import basis

# the entries compile in constants computed by basis.py: recompile when it changes
refresh_cache(__file__, [basis.__file__])

ORDERS = range(1, 7)
"""The derivative orders r with a compiled entry."""


def _gauss(r: int) -> tuple[np.ndarray, np.ndarray]:
    """r-point Gauss-Legendre nodes on [0, 1] and weights summing to 1 (exact for the
    squared r-th derivative of a degree 2r - 1 piece)."""
    x, w = np.polynomial.legendre.leggauss(r)
    return (x + 1.0) / 2.0, w / 2.0


# per order r (index r - 1): (2r, 2r) normalised Hessian and inverse endpoint matrix, (r,)
# Gauss nodes and weights; numba freezes these global tuples into each entry at compile time
_HD = tuple(np.array(basis.endpoint_hessian(r)) for r in ORDERS)
_AINV = tuple(np.linalg.inv(basis.endpoint_matrix(r)) for r in ORDERS)
_NODES = tuple(_gauss(r)[0] for r in ORDERS)
_WEIGHTS = tuple(_gauss(r)[1] for r in ORDERS)


@njit(cache=True, fastmath=True, inline="always")
def _powers(t, n, pw):
    """pw[e] = t^(e + 1 - n) for e = 0 .. n - 2 (n = 2r)."""
    inv = 1.0 / t
    pw[n - 2] = inv
    for e in range(n - 3, -1, -1):
        pw[e] = pw[e + 1] * inv


@njit(cache=True, fastmath=True, inline="always")
def _blocks(hd, r, t, pw, a, bb, c, gs, ge):
    """Blocks of segment H for duration t: a start-start, bb end-end, c start-end (free
    orders 1..r-1) and the position couplings gs (start rows), ge (end rows)."""
    _powers(t, 2 * r, pw)
    for p in range(r - 1):
        gs[p] = hd[1 + p, 0] * pw[1 + p]
        ge[p] = hd[r + 1 + p, 0] * pw[1 + p]
        for q in range(r - 1):
            s = pw[2 + p + q]
            a[p, q] = hd[1 + p, 1 + q] * s
            bb[p, q] = hd[r + 1 + p, r + 1 + q] * s
            c[p, q] = hd[1 + p, r + 1 + q] * s


@njit(cache=True, fastmath=True, inline="always")
def _solve_free(durations, d, hd, r):
    """Fill d[1..m-1, 1..r-1] with the optimal free derivatives."""
    m = durations.shape[0]
    b = r - 1
    nf = m - 1
    if b == 0 or nf == 0:
        return
    pw = np.empty(2 * r)
    a_cur = np.empty((b, b))
    b_prev = np.empty((b, b))
    b_cur = np.empty((b, b))
    c_prev = np.empty((b, b))
    c_cur = np.empty((b, b))
    gs = np.empty(b)
    ge_prev = np.empty(b)
    ge_cur = np.empty(b)
    w = np.empty((nf, b, b))  # D'_j^-1 C_j
    z = np.empty((nf, b, 3))  # D'_j^-1 y'_j
    y0 = np.empty((nf, b, 3))  # the right-hand side before elimination
    work = np.empty((b, 2 * b + 3))  # [D'_j | y'_j | C_j]
    _blocks(hd, r, durations[0], pw, a_cur, b_prev, c_prev, gs, ge_prev)
    for j in range(1, m):
        fj = j - 1
        _blocks(hd, r, durations[j], pw, a_cur, b_cur, c_cur, gs, ge_cur)
        for p in range(b):
            for ax in range(3):
                dp0 = d[j - 1, 0, ax] - d[j, 0, ax]
                dp1 = d[j, 0, ax] - d[j + 1, 0, ax]
                s = -(ge_prev[p] * dp0 + gs[p] * dp1)
                if j == 1:
                    for q in range(b):
                        s -= c_prev[q, p] * d[0, 1 + q, ax]
                if j == m - 1:
                    for q in range(b):
                        s -= c_cur[p, q] * d[m, 1 + q, ax]
                y0[fj, p, ax] = s
        for p in range(b):
            for q in range(b):
                s = b_prev[p, q] + a_cur[p, q]
                if j > 1:
                    for u in range(b):
                        s -= c_prev[u, p] * w[fj - 1, u, q]
                work[p, q] = s
            for ax in range(3):
                s = y0[fj, p, ax]
                if j > 1:
                    for u in range(b):
                        s -= c_prev[u, p] * z[fj - 1, u, ax]
                work[p, b + ax] = s
            for q in range(b):
                work[p, b + 3 + q] = c_cur[p, q]
        # D'_j is symmetric positive definite: elimination without pivoting
        for col in range(b):
            piv = 1.0 / work[col, col]
            for row in range(col + 1, b):
                f = work[row, col] * piv
                for k in range(col + 1, 2 * b + 3):
                    work[row, k] -= f * work[col, k]
        for col in range(b - 1, -1, -1):
            piv = 1.0 / work[col, col]
            for ax in range(3):
                s = work[col, b + ax]
                for k in range(col + 1, b):
                    s -= work[col, k] * z[fj, k, ax]
                z[fj, col, ax] = s * piv
            if j < m - 1:
                for q in range(b):
                    s = work[col, b + 3 + q]
                    for k in range(col + 1, b):
                        s -= work[col, k] * w[fj, k, q]
                    w[fj, col, q] = s * piv
        b_prev, b_cur = b_cur, b_prev
        c_prev, c_cur = c_cur, c_prev
        ge_prev, ge_cur = ge_cur, ge_prev
    for fj in range(nf - 1, -1, -1):
        for p in range(b):
            for ax in range(3):
                s = z[fj, p, ax]
                if fj < nf - 1:
                    for q in range(b):
                        s -= w[fj, p, q] * d[fj + 2, 1 + q, ax]
                d[fj + 1, 1 + p, ax] = s


@njit(cache=True, fastmath=True, inline="always")
def _cost(breaks, coeffs, r, nodes, weights):
    """The integral of the squared r-th derivative of the solved pieces, by r-point
    Gauss-Legendre quadrature (``nodes`` (r,) on [0, 1], ``weights`` (r,) summing to 1):
    exact for the degree 2r - 2 integrand, and a sum of squares, so it carries no
    cancellation. (The identity J = f^T H_ff f - u^T y, and the endpoint-derivative form
    e^T H e, both subtract numbers that grow as T^(1 - 2r): 2.5e-8 relative off the
    pieces' own cost at order 6, where this is 1e-13.)"""
    m = coeffs.shape[0]
    n = 2 * r
    total = 0.0
    for i in range(m):
        t = breaks[i + 1] - breaks[i]
        s = 0.0
        for g in range(r):
            tau = t * nodes[g]
            for ax in range(3):
                v = 0.0
                for k in range(n - 1, r - 1, -1):  # Horner on c_k k! / (k - r)!
                    f = 1.0
                    for j in range(k - r + 1, k + 1):
                        f *= j
                    v = v * tau + coeffs[i, k, ax] * f
                s += weights[g] * v * v
        total += t * s
    return total


@njit(cache=True, fastmath=True, inline="always")
def _closed_form(durations, waypoints, start_d, end_d, breaks, coeffs, r):
    hd, ainv, nodes, weights = _HD[r - 1], _AINV[r - 1], _NODES[r - 1], _WEIGHTS[r - 1]
    m = durations.shape[0]
    n = 2 * r
    d = np.empty((m + 1, r, 3))  # derivatives of orders 0..r-1 at every knot
    for j in range(m + 1):
        for ax in range(3):
            d[j, 0, ax] = waypoints[j, ax]
    for k in range(r - 1):
        for ax in range(3):
            d[0, k + 1, ax] = start_d[k, ax]
            d[m, k + 1, ax] = end_d[k, ax]
    _solve_free(durations, d, hd, r)
    breaks[0] = 0.0
    en = np.empty((n, 3))
    for i in range(m):
        for k in range(n):
            coeffs[i, k, 3] = 0.0  # yaw
        t = durations[i]
        breaks[i + 1] = breaks[i] + t
        inv = 1.0 / t
        tk = 1.0
        for k in range(r):
            for ax in range(3):
                coeffs[i, k, ax] = d[i, k, ax] * ainv[k, k]  # c_k = p^(k)(0) / k!
                en[k, ax] = d[i, k, ax] * tk
                en[r + k, ax] = d[i + 1, k, ax] * tk
            tk *= t
        ik = 1.0 / tk  # T^-r
        for p in range(r, n):
            for ax in range(3):
                s = 0.0
                for q in range(n):
                    s += ainv[p, q] * en[q, ax]
                coeffs[i, p, ax] = s * ik
            ik *= inv
    return _cost(breaks, coeffs, r, nodes, weights)


# One compiled entry per order: r is a constant inside each, so the block loops unroll and
# the order's constants are compiled in. Each fills breaks (M + 1,) and coeffs (M, 2r, 4)
# and returns the cost.
@njit(cache=True, fastmath=True)
def _r1(durations, waypoints, start_d, end_d, breaks, coeffs):
    return _closed_form(durations, waypoints, start_d, end_d, breaks, coeffs, 1)


@njit(cache=True, fastmath=True)
def _r2(durations, waypoints, start_d, end_d, breaks, coeffs):
    return _closed_form(durations, waypoints, start_d, end_d, breaks, coeffs, 2)


@njit(cache=True, fastmath=True)
def _r3(durations, waypoints, start_d, end_d, breaks, coeffs):
    return _closed_form(durations, waypoints, start_d, end_d, breaks, coeffs, 3)


@njit(cache=True, fastmath=True)
def _r4(durations, waypoints, start_d, end_d, breaks, coeffs):
    return _closed_form(durations, waypoints, start_d, end_d, breaks, coeffs, 4)


@njit(cache=True, fastmath=True)
def _r5(durations, waypoints, start_d, end_d, breaks, coeffs):
    return _closed_form(durations, waypoints, start_d, end_d, breaks, coeffs, 5)


@njit(cache=True, fastmath=True)
def _r6(durations, waypoints, start_d, end_d, breaks, coeffs):
    return _closed_form(durations, waypoints, start_d, end_d, breaks, coeffs, 6)


_ENTRIES = (None, _r1, _r2, _r3, _r4, _r5, _r6)


def closed_form(
    durations: np.ndarray,
    waypoints: np.ndarray,
    start_d: np.ndarray,
    end_d: np.ndarray,
    r: int,
) -> tuple[np.ndarray, np.ndarray, float]:
    """Minimum-derivative trajectory with fixed positions and end derivatives.

    Args:
        durations: (M,) segment times, s (float64, > 0, checked by the caller).
        waypoints: (M + 1, 3) positions, m (float64, finite).
        start_d, end_d: (r - 1, 3) derivatives of orders 1..r-1 at the ends (float64).
        r: derivative order, 1..6.

    Returns:
        (breaks (M + 1,) s; coefficients (M, 2r, 4) in ascending powers of local time, the
        last axis x, y, z and a zero yaw; the cost summed over the axes).
    """
    m = durations.shape[0]
    breaks = np.empty(m + 1)
    coeffs = np.empty((m, 2 * r, 4))
    cost = _ENTRIES[r](durations, waypoints, start_d, end_d, breaks, coeffs)
    return breaks, coeffs, cost
