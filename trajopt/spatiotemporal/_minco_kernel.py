"""Compiled (numba, cached) banded LU of MINCO's system M(T) and its solves, in LAPACK's band
layout and with its algorithm (``dgbtf2``: partial pivoting by rows, unblocked; ``dgbtrs``
with and without transpose); the tests check both against scipy's LAPACK ``dgbtrf`` and
``dgbtrs``. Called from ``minco.MincoSystem`` once per evaluation of the corridor problem,
where LAPACK through scipy's wrappers spent most of its time in Python (0.25 ms of the
0.42 ms an evaluation took on 19 pieces).

Arrays: ab (2 kl + ku + 1, n) the band: A[i, j] at ab[kl + ku + i - j, j] (rows 0..kl - 1
for the fill-in); piv (n,) the row each step swapped with (0-based); b (n, k) right-hand
sides, overwritten with the solutions.
"""

from __future__ import annotations

from numba import njit


@njit(cache=True)
def band_values(T, coef, power, piece, flat, ab):
    """Fill ab (zeroed) with M(T)'s entries: entry e is coef[e] x T[piece[e]]^power[e]
    (piece -1: the constant coef[e]), at flat index flat[e] of ab."""
    ab[:, :] = 0.0
    flat_ab = ab.reshape(-1)
    for e in range(coef.shape[0]):
        v = coef[e]
        if piece[e] >= 0 and power[e] > 0:
            v *= T[piece[e]] ** power[e]
        flat_ab[flat[e]] = v


@njit(cache=True)
def gbtrf(ab, kl, ku, piv):
    """LU-factorise the band ab in place (LAPACK ``dgbtf2``); returns LAPACK's info (0: ok;
    j + 1: U[j, j] is exactly zero)."""
    n = ab.shape[1]
    kv = ku + kl
    info = 0
    ju = 0
    for j in range(n):
        km = min(kl, n - 1 - j)
        jp = 0
        best = abs(ab[kv, j])
        for i in range(1, km + 1):
            if abs(ab[kv + i, j]) > best:
                best = abs(ab[kv + i, j])
                jp = i
        piv[j] = j + jp
        if ab[kv + jp, j] != 0.0:
            ju = max(ju, min(j + ku + jp, n - 1))
            if jp != 0:
                for c in range(j, ju + 1):
                    d = c - j
                    t = ab[kv + jp - d, c]
                    ab[kv + jp - d, c] = ab[kv - d, c]
                    ab[kv - d, c] = t
            if km > 0:
                r = 1.0 / ab[kv, j]
                for i in range(1, km + 1):
                    ab[kv + i, j] *= r
                for c in range(j + 1, ju + 1):
                    d = c - j
                    u = ab[kv - d, c]
                    if u != 0.0:
                        for i in range(1, km + 1):
                            ab[kv + i - d, c] -= ab[kv + i, j] * u
        elif info == 0:
            info = j + 1
    return info


@njit(cache=True)
def _swap_rows(b, p, j):
    """Swap rows p and j of b (n, k) in place (nothing when p == j)."""
    if p != j:
        for k in range(b.shape[1]):
            t = b[p, k]
            b[p, k] = b[j, k]
            b[j, k] = t


@njit(cache=True)
def gbtrs(ab, kl, ku, piv, b, trans):
    """Solve A x = b (trans 0) or A^T x = b (trans 1) in place with gbtrf's factors."""
    n = ab.shape[1]
    kv = ku + kl
    m = b.shape[1]
    if trans == 0:
        for j in range(n - 1):  # L, with the row swaps
            lm = min(kl, n - 1 - j)
            _swap_rows(b, piv[j], j)
            for i in range(1, lm + 1):
                f = ab[kv + i, j]
                for k in range(m):
                    b[j + i, k] -= f * b[j, k]
        for j in range(n - 1, -1, -1):  # U
            for k in range(m):
                b[j, k] /= ab[kv, j]
            for i in range(max(0, j - kv), j):
                f = ab[kv + i - j, j]
                for k in range(m):
                    b[i, k] -= f * b[j, k]
    else:
        for j in range(n):  # U^T
            for i in range(max(0, j - kv), j):
                f = ab[kv + i - j, j]
                for k in range(m):
                    b[j, k] -= f * b[i, k]
            for k in range(m):
                b[j, k] /= ab[kv, j]
        for j in range(n - 2, -1, -1):  # L^T, with the row swaps
            lm = min(kl, n - 1 - j)
            for i in range(1, lm + 1):
                f = ab[kv + i, j]
                for k in range(m):
                    b[j, k] -= f * b[j + i, k]
            _swap_rows(b, piv[j], j)


@njit(cache=True)
def implicit_dT(T, lam, c, rows, cols, dcoef, dpower, piece, out):
    """out (S,) = -sum_e dM_e/dT lam[rows[e]] . c[cols[e]] over the entries that vary with T
    (dM_e/dT = dcoef[e] T[piece[e]]^dpower[e])."""
    out[:] = 0.0
    for e in range(rows.shape[0]):
        s = 0.0
        for k in range(lam.shape[1]):
            s += lam[rows[e], k] * c[cols[e], k]
        out[piece[e]] -= dcoef[e] * T[piece[e]] ** dpower[e] * s
