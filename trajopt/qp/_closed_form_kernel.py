"""The compiled core of the closed-form backend (numba, cached): a block-tridiagonal solve
in the free endpoint derivatives, linear in the number of segments."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def _inv_spd(a):
    """Inverse of a small symmetric positive-definite matrix (Gauss-Jordan, no pivoting)."""
    n = a.shape[0]
    m = a.copy()
    inv = np.eye(n)
    for c in range(n):
        p = m[c, c]
        for j in range(n):
            m[c, j] /= p
            inv[c, j] /= p
        for r in range(n):
            if r != c:
                f = m[r, c]
                if f != 0.0:
                    for j in range(n):
                        m[r, j] -= f * m[c, j]
                        inv[r, j] -= f * inv[c, j]
    return inv


@njit(cache=True)
def closed_form(durations, waypoints, start_d, end_d, hd, ainv, r):
    """Minimum-derivative trajectory with fixed positions and end derivatives.

    Args:
        durations: (M,) segment times, s.
        waypoints: (M + 1, 3).
        start_d, end_d: (r - 1, 3) derivatives of orders 1..r-1 at the ends.
        hd: (2r, 2r) cost Hessian in normalised endpoint derivatives.
        ainv: (2r, 2r) inverse of the normalised endpoint matrix.
        r: derivative order.

    Returns:
        (coefficients (M, 2r, 3) in powers of local time, cost summed over axes).
    """
    m = durations.shape[0]
    n = 2 * r
    b = r - 1
    x = np.zeros((m + 1, r, 3))
    for j in range(m + 1):
        for a in range(3):
            x[j, 0, a] = waypoints[j, a]
    for k in range(b):
        for a in range(3):
            x[0, k + 1, a] = start_d[k, a]
            x[m, k + 1, a] = end_d[k, a]
    hs = np.empty((m, n, n))
    for i in range(m):
        t = durations[i]
        for p in range(n):
            for q in range(n):
                hs[i, p, q] = hd[p, q] * t ** (1 - 2 * r + p % r + q % r)
    nf = m - 1
    if b > 0 and nf > 0:
        dg = np.zeros((nf, b, b))
        off = np.zeros((nf, b, b))
        rhs = np.zeros((nf, b, 3))
        e = np.zeros((n, 3))
        for i in range(m):
            for k in range(r):
                for a in range(3):
                    e[k, a] = x[i, k, a]
                    e[r + k, a] = x[i + 1, k, a]
            hi = hs[i]
            g = hi @ e
            if i >= 1:
                for p in range(b):
                    for q in range(b):
                        dg[i - 1, p, q] += hi[1 + p, 1 + q]
                    for a in range(3):
                        rhs[i - 1, p, a] -= g[1 + p, a]
            if i + 1 <= m - 1:
                for p in range(b):
                    for q in range(b):
                        dg[i, p, q] += hi[r + 1 + p, r + 1 + q]
                    for a in range(3):
                        rhs[i, p, a] -= g[r + 1 + p, a]
            if i >= 1 and i + 1 <= m - 1:
                for p in range(b):
                    for q in range(b):
                        off[i - 1, p, q] += hi[1 + p, r + 1 + q]
        # block Thomas (the matrix is symmetric positive definite)
        dinv = np.empty((nf, b, b))
        y = rhs.copy()
        dinv[0] = _inv_spd(dg[0])
        for j in range(1, nf):
            lmat = off[j - 1].T @ dinv[j - 1]
            dg[j] -= lmat @ off[j - 1]
            y[j] -= lmat @ y[j - 1]
            dinv[j] = _inv_spd(dg[j])
        f = np.empty((nf, b, 3))
        f[nf - 1] = dinv[nf - 1] @ y[nf - 1]
        for j in range(nf - 2, -1, -1):
            f[j] = dinv[j] @ (y[j] - off[j] @ f[j + 1])
        for j in range(nf):
            for k in range(b):
                for a in range(3):
                    x[j + 1, k + 1, a] = f[j, k, a]
    coeffs = np.empty((m, n, 3))
    cost = 0.0
    e = np.zeros((n, 3))
    en = np.zeros((n, 3))
    for i in range(m):
        t = durations[i]
        for k in range(r):
            for a in range(3):
                e[k, a] = x[i, k, a]
                e[r + k, a] = x[i + 1, k, a]
                en[k, a] = e[k, a] * t**k
                en[r + k, a] = e[r + k, a] * t**k
        q = ainv @ en
        for p in range(n):
            s = t ** (-p)
            for a in range(3):
                coeffs[i, p, a] = q[p, a] * s
        he = hs[i] @ e
        for p in range(n):
            for a in range(3):
                cost += e[p, a] * he[p, a]
    return coeffs, cost
