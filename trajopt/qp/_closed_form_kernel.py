"""The compiled core of the closed-form backend (numba, cached): a block-tridiagonal solve
in the free endpoint derivatives, linear in the number of segments.

Written with explicit loops over the small (r - 1) x (r - 1) blocks so that nothing is
allocated per segment.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def _inv_spd_into(a, out, work):
    """out = inverse of the small symmetric positive-definite a (Gauss-Jordan, no pivoting)."""
    n = a.shape[0]
    for i in range(n):
        for j in range(n):
            work[i, j] = a[i, j]
            out[i, j] = 1.0 if i == j else 0.0
    for c in range(n):
        p = 1.0 / work[c, c]
        for j in range(n):
            work[c, j] *= p
            out[c, j] *= p
        for r in range(n):
            if r != c:
                f = work[r, c]
                if f != 0.0:
                    for j in range(n):
                        work[r, j] -= f * work[c, j]
                        out[r, j] -= f * out[c, j]


@njit(cache=True, fastmath=True)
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
        (coefficients (M, 2r, 4) in powers of local time, the last axis x, y, z and a zero
        yaw; cost summed over axes).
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
    # tpow[i, k] = T_i^k for k in 0..2r; hs[i] = real-endpoint Hessian of segment i
    tpow = np.empty((m, n + 1))
    hs = np.empty((m, n, n))
    for i in range(m):
        t = durations[i]
        tpow[i, 0] = 1.0
        for k in range(1, n + 1):
            tpow[i, k] = tpow[i, k - 1] * t
        base = t / tpow[i, n]  # T^(1 - 2r)
        for p in range(n):
            bp = base * tpow[i, p - r if p >= r else p]
            for q in range(p, n):
                v = hd[p, q] * bp * tpow[i, q - r if q >= r else q]
                hs[i, p, q] = v
                hs[i, q, p] = v
    nf = m - 1
    if b > 0 and nf > 0:
        dg = np.zeros((nf, b, b))
        off = np.zeros((nf, b, b))
        y = np.zeros((nf, b, 3))
        for i in range(m):
            # gradient contribution of the fixed values: g = H_i e_fixed (free entries are 0)
            hi = hs[i]
            if i >= 1:
                for p in range(1, r):
                    for a in range(3):
                        g0 = 0.0
                        for q in range(r):
                            g0 += hi[p, q] * x[i, q, a] + hi[p, r + q] * x[i + 1, q, a]
                        y[i - 1, p - 1, a] -= g0
                    for q in range(b):
                        dg[i - 1, p - 1, q] += hi[p, 1 + q]
            if i + 1 <= m - 1:
                for p in range(1, r):
                    for a in range(3):
                        g1 = 0.0
                        for q in range(r):
                            g1 += hi[r + p, q] * x[i, q, a] + hi[r + p, r + q] * x[i + 1, q, a]
                        y[i, p - 1, a] -= g1
                    for q in range(b):
                        dg[i, p - 1, q] += hi[r + p, r + 1 + q]
                if i >= 1:
                    for p in range(b):
                        for q in range(b):
                            off[i - 1, p, q] += hi[1 + p, r + 1 + q]
        # block Thomas (the matrix is symmetric positive definite)
        dinv = np.empty((nf, b, b))
        work = np.empty((b, b))
        lmat = np.empty((b, b))
        _inv_spd_into(dg[0], dinv[0], work)
        for j in range(1, nf):
            # L = off[j-1]^T dinv[j-1]; dg[j] -= L off[j-1]; y[j] -= L y[j-1]
            for p in range(b):
                for q in range(b):
                    s = 0.0
                    for u in range(b):
                        s += off[j - 1, u, p] * dinv[j - 1, u, q]
                    lmat[p, q] = s
            for p in range(b):
                for q in range(b):
                    s = 0.0
                    for u in range(b):
                        s += lmat[p, u] * off[j - 1, u, q]
                    dg[j, p, q] -= s
                for a in range(3):
                    s = 0.0
                    for u in range(b):
                        s += lmat[p, u] * y[j - 1, u, a]
                    y[j, p, a] -= s
            _inv_spd_into(dg[j], dinv[j], work)
        tmp = np.empty((b, 3))
        for j in range(nf - 1, -1, -1):
            for p in range(b):
                for a in range(3):
                    s = y[j, p, a]
                    if j < nf - 1:
                        for u in range(b):
                            s -= off[j, p, u] * x[j + 2, u + 1, a]
                    tmp[p, a] = s
            for p in range(b):
                for a in range(3):
                    s = 0.0
                    for u in range(b):
                        s += dinv[j, p, u] * tmp[u, a]
                    x[j + 1, p + 1, a] = s
    coeffs = np.zeros((m, n, 4))
    cost = 0.0
    e = np.empty((n, 3))
    en = np.empty((n, 3))
    for i in range(m):
        for k in range(r):
            for a in range(3):
                e[k, a] = x[i, k, a]
                e[r + k, a] = x[i + 1, k, a]
                en[k, a] = e[k, a] * tpow[i, k]
                en[r + k, a] = e[r + k, a] * tpow[i, k]
        # rows k < r of the inverse endpoint matrix are 1/k! on the diagonal (q_k = d_k / k!)
        for p in range(r):
            for a in range(3):
                coeffs[i, p, a] = en[p, a] * ainv[p, p] / tpow[i, p]
        for p in range(r, n):
            for a in range(3):
                s = 0.0
                for q in range(n):
                    s += ainv[p, q] * en[q, a]
                coeffs[i, p, a] = s / tpow[i, p]
        for a in range(3):
            s = 0.0
            for p in range(n):
                ep = e[p, a]
                s += hs[i, p, p] * ep * ep
                for q in range(p + 1, n):
                    s += 2.0 * hs[i, p, q] * ep * e[q, a]
            cost += s
    return coeffs, cost
