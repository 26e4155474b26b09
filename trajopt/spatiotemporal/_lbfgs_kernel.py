"""Compiled (numba, cached) evaluation of the corridor problem in unbounded variables and
the L-BFGS that minimises it (``lbfgs_backend``'s ``compiled`` method; its docstring states
the model). One call per solve: no Python between iterations.

Variables x = (q (S - 1, 3) column-major, tau (S,)): the joins themselves, and for duration
i T = T_min,i + m(tau) with m(tau) = e^tau, onto (T_min,i, inf), so no bound is needed (the
upper bound is checked on the result). Steps in tau are relative steps in T - T_min.
GCOPTER's C^2 rational map (tau^2 / 2 + tau + 1 above 0) steps additively instead: on the
shared lab maps it flew maze_2022_3 in 2.71 s against 2.61 s with e^tau, and test_maze in
3.85 against 3.83 s (the report set's nominal flights).

The objective and gradient in (c, T) are ``_penalty_kernel.corridor_penalty``'s, carried
to (q, T) by MINCO's adjoint (``_minco_kernel``) and to tau by the map's derivative. The
L-BFGS is the textbook two-loop recursion (Nocedal & Wright, Alg. 7.4) with the
Lewis-Overton weak-Wolfe line search (bisection and doubling; GCOPTER's ``lbfgs.hpp``
uses the same), stopping when the objective fell by less than ``delta`` over the last ``past``
iterations, the gradient is below ``gtol`` relative, or at ``max_iter``.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from quadlab.maps._kernel_cache import refresh_cache
from quadlab.trajopt.spatiotemporal import _minco_kernel, _penalty_kernel
from quadlab.trajopt.spatiotemporal._minco_kernel import band_values, gbtrf, gbtrs, implicit_dT
from quadlab.trajopt.spatiotemporal._penalty_kernel import corridor_penalty

# the solve inlines the MINCO and penalty kernels: a change there recompiles it
refresh_cache(__file__, [_minco_kernel.__file__, _penalty_kernel.__file__])


@njit(cache=True)
def time_map(tau):
    """(T - T_min, its derivative) = (e^tau, e^tau)."""
    e = np.exp(tau)
    return e, e


@njit(cache=True)
def time_unmap(y):
    """tau with m(tau) = y > 0."""
    return np.log(y)


@njit(cache=True)
def evaluate(x, S, start, goal, tmin, mi, mk, P, weight, mu):
    """(objective, gradient (n,), coefficients (8S, 3), T (S,)) at x.

    mi: MINCO's integer arrays (power, piece, flat, join_rows, var_rows, var_cols,
    var_dpower, var_piece, lower, upper); mk: its float arrays (coef, var_dcoef); P: the
    penalty kernel's constant arguments after (c, T) up to the snap weight (a tuple)."""
    nq = 3 * (S - 1)
    power, piece, flat, join_rows, var_rows, var_cols, var_dpower, var_piece, kl, ku = mi
    coef, var_dcoef = mk
    T = np.empty(S)
    dT = np.empty(S)
    for i in range(S):
        y, d = time_map(x[nq + i])
        T[i] = tmin[i] + y
        dT[i] = d
    n = 8 * S
    ab = np.empty((2 * kl + ku + 1, n))
    band_values(T, coef, power, piece, flat, ab)
    piv = np.empty(n, dtype=np.int64)
    grad = np.zeros(x.shape[0])
    c = np.zeros((n, 3))
    if gbtrf(ab, kl, ku, piv) != 0:
        return np.inf, grad, c, T
    c[0] = start
    for k in range(3):
        for j in range(S - 1):
            c[join_rows[j], k] = x[k * (S - 1) + j]
    c[n - 4] = goal
    gbtrs(ab, kl, ku, piv, c, 0)
    f, gc, gT, _ = corridor_penalty(
        c, T, P[0], P[1], P[2], P[3], P[4], P[5], P[6], P[7], P[8], P[9], P[10], P[11],
        P[12], P[13], weight, 4, mu,
    )  # fmt: skip
    lam = gc.copy()
    gbtrs(ab, kl, ku, piv, lam, 1)
    gTi = np.empty(S)
    implicit_dT(T, lam, c, var_rows, var_cols, var_dcoef, var_dpower, var_piece, gTi)
    for k in range(3):
        for j in range(S - 1):
            grad[k * (S - 1) + j] = lam[join_rows[j], k]
    for i in range(S):
        grad[nq + i] = (gT[i] + gTi[i]) * dT[i]
    return f, grad, c, T


@njit(cache=True)
def minimise(x, S, start, goal, tmin, mi, mk, P, weight, mu, memory, max_iter, past, delta,
             gtol):  # fmt: skip
    """L-BFGS from x (see the module's docstring); returns (x, f, iterations, evaluations,
    status: 0 converged (objective), 1 converged (gradient), 2 iteration cap, 3 the line
    search failed)."""
    n = x.shape[0]
    s_hist = np.zeros((memory, n))
    y_hist = np.zeros((memory, n))
    rho = np.zeros(memory)
    alpha = np.zeros(memory)
    f, g, _, _ = evaluate(x, S, start, goal, tmin, mi, mk, P, weight, mu)
    evals = 1
    hist_f = np.full(past + 1, np.inf)
    hist_f[0] = f
    k = 0
    stored = 0
    head = 0
    status = 2
    gamma = 1.0
    gnorm0 = max(np.sqrt(np.sum(g * g)), 1e-300)
    d = -g / gnorm0
    step = 1.0
    for it in range(max_iter):
        k = it + 1
        # Lewis-Overton line search: Armijo c1 = 1e-4, weak Wolfe c2 = 0.9
        dg0 = np.sum(d * g)
        if dg0 >= 0.0:  # not a descent direction: restart along the gradient
            d = -g
            dg0 = np.sum(d * g)
            stored = 0
        lo_s, hi_s = 0.0, np.inf
        t = step
        ok = False
        for _ in range(60):
            xn = x + t * d
            fn, gn, _, _ = evaluate(xn, S, start, goal, tmin, mi, mk, P, weight, mu)
            evals += 1
            if not np.isfinite(fn) or fn > f + 1e-4 * t * dg0:
                hi_s = t
            elif np.sum(gn * d) < 0.9 * dg0:
                lo_s = t
            else:
                ok = True
                break
            if hi_s < np.inf:
                t = 0.5 * (lo_s + hi_s)
            else:
                t = 2.0 * lo_s
            if hi_s - lo_s < 1e-16 * max(1.0, hi_s):
                break
        if not ok:
            status = 3
            break
        sv = xn - x
        yv = gn - g
        x = xn
        f = fn
        g = gn
        sy = np.sum(sv * yv)
        if sy > 1e-16 * np.sum(yv * yv):
            s_hist[head] = sv
            y_hist[head] = yv
            rho[head] = 1.0 / sy
            gamma = sy / np.sum(yv * yv)
            head = (head + 1) % memory
            stored = min(stored + 1, memory)
        hist_f[k % (past + 1)] = f
        if np.sqrt(np.sum(g * g)) <= gtol * max(1.0, np.sqrt(np.sum(x * x))):
            status = 1
            break
        if k >= past:
            old = hist_f[(k - past) % (past + 1)]
            if old - f <= delta:
                status = 0
                break
        # the two-loop recursion
        qv = -g.copy()
        for i in range(stored):
            j = (head - 1 - i) % memory
            alpha[j] = rho[j] * np.sum(s_hist[j] * qv)
            qv -= alpha[j] * y_hist[j]
        qv *= gamma
        for i in range(stored - 1, -1, -1):
            j = (head - 1 - i) % memory
            b = rho[j] * np.sum(y_hist[j] * qv)
            qv += (alpha[j] - b) * s_hist[j]
        d = qv
        step = 1.0
    return x, f, k, evals, status
