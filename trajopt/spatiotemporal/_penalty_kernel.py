"""Compiled (numba, cached) objective of the corridor problem's penalty method and its exact
gradient in the pieces' real-time coefficients and durations (reverse mode by hand; the
tests check it against casadi's automatic derivative and finite differences). The model it
computes is stated in ``lbfgs_backend``; this module only computes.

Arrays: c (8S, 3) real-time coefficients (8 per piece, powers of the time since the piece's
start), T (S,) durations, s; P0..P3 the (rows_k, 8) maps from a piece's normalised
coefficients to the Bernstein coefficients of its k-th derivative in normalised time
(``basis.control_point_matrix``); lo, hi (S, 16, 3) the penalised box faces per position
coefficient, m; kept (S, 16) the budget's factor per position coefficient; extra, scale (S,)
the budget's per-piece parts; lim = (max speed m/s, thrust m/s^2, tan^2 of the tilt, the
vertical floor m/s^2, the jerk bound m/s^3, gravity m/s^2), already tightened.
"""

from __future__ import annotations

import numpy as np
from numba import njit

BOX_SCALE = 0.01
"""m: a corridor violation of this much counts as much as a limit broken by 100 %."""
EPS = 1e-12
"""Added under the budget's square roots (smooth at zero)."""


@njit(cache=True)
def _map_into(P, X, scale, out):
    """out = scale * P @ X for P (rows, 8), X (8, 3) (loops: no temporaries)."""
    for r in range(P.shape[0]):
        for k in range(3):
            acc = 0.0
            for n in range(P.shape[1]):
                acc += P[r, n] * X[n, k]
            out[r, k] = scale * acc


@njit(cache=True)
def _map_back(P, G, scale, out):
    """out += scale * P^T @ G for P (rows, 8), G (rows, 3) (loops: no temporaries)."""
    for n in range(P.shape[1]):
        for k in range(3):
            acc = 0.0
            for r in range(P.shape[0]):
                acc += P[r, n] * G[r, k]
            out[n, k] += scale * acc


@njit(cache=True)
def _pnorm(X, p):
    """(sum_r |X_r|^(2p))^(1/p) over the rows of X (rows, 3): a smooth upper bound of the
    largest |X_r|^2."""
    total = 0.0
    for r in range(X.shape[0]):
        total += (X[r, 0] ** 2 + X[r, 1] ** 2 + X[r, 2] ** 2) ** p
    return total ** (1.0 / p)


@njit(cache=True)
def _pnorm_back(X, norm, g, p, grad):
    """Add g x d(_pnorm(X, p))/dX to grad (rows, 3), where norm = _pnorm(X, p) > 0."""
    for r in range(X.shape[0]):
        x2 = X[r, 0] ** 2 + X[r, 1] ** 2 + X[r, 2] ** 2
        d = g * (x2 / norm) ** (p - 1) * 2
        for k in range(3):
            grad[r, k] += d * X[r, k]


@njit(cache=True)
def _phi(v, mu):
    """(phi(v), phi'(v)) of a violation v > 0: the cubic v^3 for mu = 0, else the smoothed
    exact (L1) penalty, v^3 / mu^2 - v^4 / (2 mu^3) below mu and v - mu / 2 above (C^2)."""
    if mu == 0.0:
        return v * v * v, 3.0 * v * v
    if v < mu:
        r = v / mu
        return v * r * r * (1.0 - 0.5 * r), r * r * (3.0 - 2.0 * r)
    return v - 0.5 * mu, 1.0


@njit(cache=True)
def _ball(X, bound, weight, mu, grad, pen):
    """pen plus sum_r phi(|X_r|^2 / bound^2 - 1) over the rows of X (rows, 3) where
    positive, its gradient times ``weight`` added to grad."""
    for r in range(X.shape[0]):
        v = (X[r, 0] ** 2 + X[r, 1] ** 2 + X[r, 2] ** 2) / bound**2 - 1
        if v > 0:
            val, der = _phi(v, mu)
            pen += val
            d = weight * der * 2 / bound**2
            for k in range(3):
                grad[r, k] += d * X[r, k]
    return pen


@njit(cache=True)
def corridor_penalty(
    c, T, P0, P1, P2, P3, lo, hi, kept, extra, scale, floor, jerk_gain, accel_gain, lim,
    snap_weight, weight, p, mu,
):  # fmt: skip
    """(objective s, d/dc (8S, 3), explicit d/dT (S,), budgets e (S,) m) of
    sum T + snap_weight * snap + weight * sum phi(max(violation, 0)) (``lbfgs_backend``;
    phi the cubic for mu = 0, else the smoothed exact penalty of width mu: ``_phi``)."""
    S = T.shape[0]
    vmax, fmax, tan2, floor_z, jmax, g = lim[0], lim[1], lim[2], lim[3], lim[4], lim[5]
    n0, n1, n2, n3 = P0.shape[0], P1.shape[0], P2.shape[0], P3.shape[0]
    Q = np.empty((S, 8, 3))
    V = np.empty((S, n1, 3))
    A = np.empty((S, n2, 3))
    J = np.empty((S, n3, 3))
    B = np.empty((S, n0, 3))
    jn = np.empty(S)
    an = np.empty(S)
    for i in range(S):
        Ti = T[i]
        for n in range(8):
            for k in range(3):
                Q[i, n, k] = c[8 * i + n, k] * Ti**n
        _map_into(P0, Q[i], 1.0, B[i])
        _map_into(P1, Q[i], 1.0 / Ti, V[i])
        _map_into(P2, Q[i], 1.0 / Ti**2, A[i])
        _map_into(P3, Q[i], 1.0 / Ti**3, J[i])
        jn[i] = _pnorm(J[i], p)
        an[i] = _pnorm(A[i], p)
    jb = np.empty(S)
    ab = np.empty(S)
    e = np.empty(S)
    for i in range(S):
        if i == 0:
            jb[i], ab[i] = jn[i], an[i]
        else:
            jb[i] = (jn[i] ** p + jn[i - 1] ** p) ** (1.0 / p)
            ab[i] = (an[i] ** p + an[i - 1] ** p) ** (1.0 / p)
        e[i] = (
            floor
            + extra[i]
            + scale[i] * (jerk_gain * np.sqrt(jb[i] + EPS) + accel_gain * np.sqrt(ab[i] + EPS))
        )
    f = 0.0
    pen = 0.0
    gQ = np.zeros((S, 8, 3))
    gA = np.zeros((S, n2, 3))
    gJ = np.zeros((S, n3, 3))
    gT = np.zeros(S)
    ge = np.zeros(S)
    gB = np.empty((n0, 3))
    gV = np.empty((n1, 3))
    for i in range(S):
        Ti = T[i]
        f += Ti
        gT[i] += 1.0
        gB[:] = 0.0
        for r in range(n0):
            for k in range(3):
                v = (lo[i, r, k] + kept[i, r] * e[i] - B[i, r, k]) / BOX_SCALE
                if v > 0:
                    val, der = _phi(v, mu)
                    pen += val
                    d = weight * der / BOX_SCALE
                    gB[r, k] -= d
                    ge[i] += d * kept[i, r]
                v = (B[i, r, k] - hi[i, r, k] + kept[i, r] * e[i]) / BOX_SCALE
                if v > 0:
                    val, der = _phi(v, mu)
                    pen += val
                    d = weight * der / BOX_SCALE
                    gB[r, k] += d
                    ge[i] += d * kept[i, r]
        gV[:] = 0.0
        pen = _ball(V[i], vmax, weight, mu, gV, pen)  # speed
        for r in range(n2):
            ax, ay, fz = A[i, r, 0], A[i, r, 1], A[i, r, 2] + g
            h2 = ax * ax + ay * ay
            v = (h2 + fz * fz) / fmax**2 - 1  # thrust ball
            if v > 0:
                val, der = _phi(v, mu)
                pen += val
                d = weight * der * 2 / fmax**2
                gA[i, r, 0] += d * ax
                gA[i, r, 1] += d * ay
                gA[i, r, 2] += d * fz
            v = (h2 - tan2 * fz * fz) / g**2  # tilt
            if v > 0:
                val, der = _phi(v, mu)
                pen += val
                d = weight * der * 2 / g**2
                gA[i, r, 0] += d * ax
                gA[i, r, 1] += d * ay
                gA[i, r, 2] -= d * tan2 * fz
            v = (floor_z - fz) / g  # vertical floor
            if v > 0:
                val, der = _phi(v, mu)
                pen += val
                gA[i, r, 2] -= weight * der / g
        pen = _ball(J[i], jmax, weight, mu, gJ[i], pen)  # jerk for the body rate
        _map_back(P0, gB, 1.0, gQ[i])
        _map_back(P1, gV, 1.0 / Ti, gQ[i])
        for r in range(n1):
            for k in range(3):
                gT[i] -= gV[r, k] * V[i, r, k] / Ti
    f += weight * pen
    # the budgets' dependence on the jerk and acceleration p-norms (piece i and i - 1)
    gjn = np.zeros(S)
    gan = np.zeros(S)
    for i in range(S):
        if ge[i] == 0.0:
            continue
        gjb = ge[i] * scale[i] * jerk_gain * 0.5 / np.sqrt(jb[i] + EPS)
        gab = ge[i] * scale[i] * accel_gain * 0.5 / np.sqrt(ab[i] + EPS)
        if i == 0:
            gjn[i] += gjb
            gan[i] += gab
        else:
            for m in (i - 1, i):
                if jb[i] > 0:
                    gjn[m] += gjb * (jn[m] / jb[i]) ** (p - 1)
                if ab[i] > 0:
                    gan[m] += gab * (an[m] / ab[i]) ** (p - 1)
    for i in range(S):
        if gjn[i] != 0.0 and jn[i] > 0:
            _pnorm_back(J[i], jn[i], gjn[i], p, gJ[i])
        if gan[i] != 0.0 and an[i] > 0:
            _pnorm_back(A[i], an[i], gan[i], p, gA[i])
    gc = np.zeros((8 * S, 3))
    for i in range(S):
        Ti = T[i]
        _map_back(P2, gA[i], 1.0 / Ti**2, gQ[i])
        _map_back(P3, gJ[i], 1.0 / Ti**3, gQ[i])
        for r in range(n2):
            for k in range(3):
                gT[i] -= 2 * gA[i, r, k] * A[i, r, k] / Ti
        for r in range(n3):
            for k in range(3):
                gT[i] -= 3 * gJ[i, r, k] * J[i, r, k] / Ti
        for n in range(8):
            for k in range(3):
                gc[8 * i + n, k] = gQ[i, n, k] * Ti**n
                gT[i] += gQ[i, n, k] * Q[i, n, k] * n / Ti
        # the snap integral: sum over axes of c^T H(T) c, H_ab = a!/(a-4)! b!/(b-4)! T^e / e
        for a in range(4, 8):
            fa = a * (a - 1) * (a - 2) * (a - 3)
            for b in range(4, 8):
                fb = b * (b - 1) * (b - 2) * (b - 3)
                ex = a + b - 7
                h = fa * fb * Ti**ex / ex
                for k in range(3):
                    cc = c[8 * i + a, k] * c[8 * i + b, k]
                    f += snap_weight * h * cc
                    gc[8 * i + a, k] += 2 * snap_weight * h * c[8 * i + b, k]
                    gT[i] += snap_weight * fa * fb * Ti ** (ex - 1) * cc
    return f, gc, gT, e
