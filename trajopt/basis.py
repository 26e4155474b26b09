"""The monomial basis on a unit interval, kept separate from any solver.

A segment of duration T is written in normalised time s = t / T in [0, 1] as
``p(t) = sum_n q_n s^n``; its real coefficients (powers of t) are ``c_n = q_n / T^n`` and
its k-th time derivative is ``T^-k d^k q / ds^k``. Matrices here are for s in [0, 1].
"""

from __future__ import annotations

from functools import lru_cache
from math import comb, factorial

import numpy as np


def falling(n: int, k: int) -> float:
    """n! / (n - k)!, the factor of the k-th derivative of s^n (0 when k > n)."""
    return 0.0 if k > n else float(factorial(n) // factorial(n - k))


@lru_cache(maxsize=64)
def derivative_row(degree: int, k: int, s: float) -> np.ndarray:
    """(degree + 1,) row r with ``r @ q = d^k/ds^k sum q_n s^n`` at s."""
    row = np.zeros(degree + 1)
    for n in range(k, degree + 1):
        row[n] = falling(n, k) * (s ** (n - k) if n > k else 1.0)
    row.flags.writeable = False
    return row


def derivative_rows(degree: int, k: int, s: np.ndarray) -> np.ndarray:
    """(N, degree + 1) rows of :func:`derivative_row` for an array of s."""
    s = np.asarray(s, dtype=float)
    n = np.arange(degree + 1)
    fac = np.array([falling(int(i), k) for i in n])
    p = np.clip(n - k, 0, None)
    return fac * np.where(n >= k, s[:, None] ** p, 0.0)


@lru_cache(maxsize=16)
def cost_hessian(degree: int, r: int) -> np.ndarray:
    """(D+1, D+1) H with ``q^T H q = integral_0^1 (d^r q / ds^r)^2 ds``."""
    h = np.zeros((degree + 1, degree + 1))
    for a in range(r, degree + 1):
        for b in range(r, degree + 1):
            h[a, b] = falling(a, r) * falling(b, r) / (a + b - 2 * r + 1)
    h.flags.writeable = False
    return h


@lru_cache(maxsize=16)
def endpoint_matrix(r: int) -> np.ndarray:
    """(2r, 2r) A mapping degree-(2r-1) coefficients q to [q^(k)(0) for k < r, q^(k)(1) for k < r]."""
    d = 2 * r - 1
    a = np.vstack(
        [derivative_row(d, k, 0.0) for k in range(r)]
        + [derivative_row(d, k, 1.0) for k in range(r)]
    )
    a.flags.writeable = False
    return a


@lru_cache(maxsize=16)
def endpoint_hessian(r: int) -> np.ndarray:
    """(2r, 2r) cost Hessian in normalised endpoint derivatives: A^-T H A^-1."""
    ainv = np.linalg.inv(endpoint_matrix(r))
    h = ainv.T @ cost_hessian(2 * r - 1, r) @ ainv
    h = 0.5 * (h + h.T)
    h.flags.writeable = False
    return h


def to_real_coefficients(q: np.ndarray, durations: np.ndarray) -> np.ndarray:
    """Normalised coefficients (M, D+1, ...) to powers of local time t: c_n = q_n / T^n."""
    n = np.arange(q.shape[1])
    scale = durations[:, None] ** (-n[None, :])
    return q * scale.reshape(scale.shape + (1,) * (q.ndim - 2))


@lru_cache(maxsize=16)
def bernstein_matrix(n: int) -> np.ndarray:
    """(n+1, n+1) M with Bernstein coefficients = M @ monomial coefficients on [0, 1].

    By the convex-hull property a degree-n polynomial on [0, 1] lies within the convex hull
    of its Bernstein coefficients."""
    m = np.zeros((n + 1, n + 1))
    for k in range(n + 1):
        for i in range(k + 1):
            m[k, i] = comb(k, i) / comb(n, i)
    m.flags.writeable = False
    return m


@lru_cache(maxsize=64)
def control_point_matrix(degree: int, k: int, pieces: int) -> np.ndarray:
    """(pieces * (degree - k + 1), degree + 1) C with ``C @ q`` the Bernstein coefficients
    of ``d^k q / ds^k`` on each of ``pieces`` equal sub-intervals of [0, 1], stacked.

    Every value of the k-th derivative on [0, 1] lies in the convex hull of the rows'
    values on its sub-interval (rows ``j * (degree - k + 1)`` to ``(j + 1) * (degree - k + 1)``),
    and the first and last rows are the values at s = 0 and s = 1."""
    m = degree - k
    deriv = np.zeros((m + 1, degree + 1))  # monomial coefficients of the k-th derivative
    for n in range(k, degree + 1):
        deriv[n - k, n] = falling(n, k)
    h = 1.0 / pieces
    blocks = []
    for p in range(pieces):
        a = p * h
        shift = np.zeros((m + 1, m + 1))  # u-coefficients of r(a + h u) from r's
        for n in range(m + 1):
            for j in range(n + 1):
                shift[j, n] = comb(n, j) * a ** (n - j) * h**j
        blocks.append(bernstein_matrix(m) @ shift @ deriv)
    c = np.vstack(blocks)
    c.flags.writeable = False
    return c
