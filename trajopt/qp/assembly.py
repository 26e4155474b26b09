"""The sparse QP in normalised coefficients, shared by the OSQP backend.

Variables: q[i, a, n], the coefficient of s^n (s = t / T_i) of axis a on segment i, stored
at index ``(i * 3 + a) * (D + 1) + n``. Rows involving derivatives of order k are scaled by
T^k so every row is O(1) whatever the segment times.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from quadlab.trajopt.basis import cost_hessian, derivative_rows
from quadlab.trajopt.qp.problem import MinDerivativeProblem


@dataclass(frozen=True)
class SparseQP:
    """minimise 1/2 z^T P z subject to l <= A z <= u (equality rows have l = u)."""

    P: sp.csc_matrix
    A: sp.csc_matrix
    lower: np.ndarray
    upper: np.ndarray
    num_equalities: int


def _rows(builder: list, row0: int, cols: np.ndarray, vals: np.ndarray) -> None:
    builder.append((row0, cols, vals))


def assemble(problem: MinDerivativeProblem) -> SparseQP:
    """Build the sparse QP of ``problem``."""
    r, d, m = problem.order, problem.degree, problem.num_segments
    nc = d + 1
    t = problem.durations
    w = problem.waypoints
    nvar = m * 3 * nc

    def var(i, a):  # (..., nc) column indices of segment i, axis a
        return (np.asarray(i)[..., None] * 3 + np.asarray(a)[..., None]) * nc + np.arange(nc)

    # cost
    h0 = np.asarray(cost_hessian(d, r))
    scale = np.repeat(2.0 * t ** (1 - 2 * r), 3)  # one block per (segment, axis)
    base = np.arange(m * 3)[:, None, None] * nc
    prow = np.broadcast_to(base + np.arange(nc)[None, :, None], (m * 3, nc, nc))
    pcol = np.broadcast_to(base + np.arange(nc)[None, None, :], (m * 3, nc, nc))
    pval = scale[:, None, None] * h0[None]
    nz = pval != 0
    p_mat = sp.csc_matrix((pval[nz], (prow[nz], pcol[nz])), shape=(nvar, nvar))

    rows_i, cols_i, vals_i, lo, hi = [], [], [], [], []
    nrow = 0

    def add(cols: np.ndarray, vals: np.ndarray, bound_lo: np.ndarray, bound_hi: np.ndarray) -> None:
        # cols, vals: (R, nnz) per row
        nonlocal nrow
        k = cols.shape[0]
        rows_i.append(np.repeat(np.arange(nrow, nrow + k), cols.shape[1]))
        cols_i.append(cols.ravel())
        vals_i.append(vals.ravel())
        lo.append(np.broadcast_to(bound_lo, (k,)))
        hi.append(np.broadcast_to(bound_hi, (k,)))
        nrow += k

    seg, ax = np.meshgrid(np.arange(m), np.arange(3), indexing="ij")
    seg, ax = seg.ravel(), ax.ravel()
    row0 = derivative_rows(d, 0, np.zeros(1))[0]
    row1 = derivative_rows(d, 0, np.ones(1))[0]
    free = problem.free_waypoints if problem.free_waypoints is not None else np.zeros(m + 1, bool)
    fix0, fix1 = ~free[seg], ~free[seg + 1]
    add(
        var(seg[fix0], ax[fix0]),
        np.tile(row0, (int(fix0.sum()), 1)),
        w[seg[fix0], ax[fix0]],
        w[seg[fix0], ax[fix0]],
    )
    add(
        var(seg[fix1], ax[fix1]),
        np.tile(row1, (int(fix1.sum()), 1)),
        w[seg[fix1] + 1, ax[fix1]],
        w[seg[fix1] + 1, ax[fix1]],
    )
    jf = np.nonzero(free)[0]
    if len(jf):  # a free waypoint: positions continuous across it
        j, a = np.meshgrid(jf, np.arange(3), indexing="ij")
        j, a = j.ravel(), a.ravel()
        cols = np.hstack([var(j - 1, a), var(j, a)])
        vals = np.hstack([np.tile(row1, (len(j), 1)), -np.tile(row0, (len(j), 1))])
        add(cols, vals, np.zeros(len(j)), np.zeros(len(j)))
    for k in range(1, r):
        rk0 = derivative_rows(d, k, np.zeros(1))[0]
        rk1 = derivative_rows(d, k, np.ones(1))[0]
        if m > 1:
            j, a = np.meshgrid(np.arange(1, m), np.arange(3), indexing="ij")
            j, a = j.ravel(), a.ravel()
            ratio = (t[j] / t[j - 1]) ** k
            cols = np.hstack([var(j - 1, a), var(j, a)])
            vals = np.hstack([ratio[:, None] * rk1, -np.tile(rk0, (len(j), 1))])
            add(cols, vals, np.zeros(len(j)), np.zeros(len(j)))
        a3 = np.arange(3)
        v0 = problem.start_derivatives[k - 1] * t[0] ** k
        v1 = problem.end_derivatives[k - 1] * t[-1] ** k
        add(var(np.zeros(3, int), a3), np.tile(rk0, (3, 1)), v0, v0)
        add(var(np.full(3, m - 1), a3), np.tile(rk1, (3, 1)), v1, v1)
    neq = nrow
    c = problem.constraints
    if c is not None and len(c):
        s = c.tau / t[c.segment]
        for k in np.unique(c.order):
            sel = np.nonzero(c.order == k)[0]
            rk = derivative_rows(d, int(k), s[sel])  # (R, nc)
            cols = np.hstack([var(c.segment[sel], np.full(len(sel), a)) for a in range(3)])
            vals = np.hstack([c.direction[sel, a, None] * rk for a in range(3)])
            scale = t[c.segment[sel]] ** int(k)
            add(cols, vals, c.lower[sel] * scale, c.upper[sel] * scale)
    a_mat = sp.csc_matrix(
        (np.concatenate(vals_i), (np.concatenate(rows_i), np.concatenate(cols_i))),
        shape=(nrow, nvar),
    )
    return SparseQP(
        p_mat, a_mat, np.concatenate(lo).astype(float), np.concatenate(hi).astype(float), neq
    )


def coefficients_from_vector(z: np.ndarray, problem: MinDerivativeProblem) -> np.ndarray:
    """(M, D + 1, 3) normalised coefficients from the stacked variable vector."""
    m, nc = problem.num_segments, problem.degree + 1
    return z.reshape(m, 3, nc).transpose(0, 2, 1)
