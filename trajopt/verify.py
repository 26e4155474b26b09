"""Margin checks of trajectories by the collision layer's rule.

Samples are taken every dt with dt chosen so that the curve between two samples is at
most ``spacing`` long, using a rigorous speed bound: each segment is split into pieces, the
velocity on each piece is written in the Bernstein basis, and by the convex-hull property
every velocity component lies within its Bernstein coefficients. Each sample then needs
clearance >= margin + spacing / 2 (checked with fcl spheres), so no wall can slip between.
"""

from __future__ import annotations

from math import comb

import numpy as np
from quadlab.maps import CollisionChecker, MarginCheck, World, check_samples
from quadlab.trajopt.basis import bernstein_matrix
from quadlab.trajopt.trajectory import PiecewisePolynomial


def speed_bound(traj: PiecewisePolynomial, pieces: int = 16) -> np.ndarray:
    """(S,) rigorous upper bounds on the speed (m/s) within each segment.

    Args:
        traj: the trajectory.
        pieces: sub-intervals per segment (more: tighter bound).
    """
    d = traj.degree
    if d == 0:
        return np.zeros(traj.num_segments)
    n = np.arange(1, d + 1)
    vel = traj.coeffs[:, 1:, :3] * n[None, :, None]  # (S, d, 3): powers 0..d-1 of local t
    h = traj.durations / pieces  # (S,)
    a = h[:, None] * np.arange(pieces)[None, :]  # (S, J) piece starts
    deg = d - 1
    k = np.arange(deg + 1)
    binom = np.array([[comb(int(i), int(j)) for j in k] for i in k], dtype=float)  # C(i, j)
    # coefficient of u^j of v(a + h u) = sum_i v_i C(i, j) a^(i - j) h^j
    expo = np.clip(k[:, None] - k[None, :], 0, None)
    shift = binom[None, None] * a[:, :, None, None] ** expo[None, None] * (k[None, :] <= k[:, None])
    shift = shift * h[:, None, None, None] ** k[None, None, None, :]
    u_coef = np.einsum("sjik,sia->sjka", shift, vel)  # (S, J, deg+1, 3)
    bern = np.einsum("mk,sjka->sjma", bernstein_matrix(deg), u_coef)
    per_axis = np.abs(bern).max(axis=2)  # (S, J, 3)
    return np.linalg.norm(per_axis, axis=2).max(axis=1)


def verification_samples(
    traj: PiecewisePolynomial, spacing: float = 0.01
) -> tuple[np.ndarray, float]:
    """((N,) sample times, dt) with the curve between consecutive samples <= spacing m long."""
    vmax = float(speed_bound(traj).max())
    dt = traj.duration if vmax <= 0 else min(traj.duration, spacing / vmax)
    n = int(np.ceil(traj.duration / dt))
    return np.linspace(0.0, traj.duration, n + 1), traj.duration / n


def verify_trajectory(
    world: World,
    traj: PiecewisePolynomial,
    margin: float,
    spacing: float = 0.01,
    checker: CollisionChecker | None = None,
) -> MarginCheck:
    """Whether ``traj`` keeps ``margin`` (m) from every obstacle, by the sampling rule.

    Args:
        world: the World.
        traj: the trajectory.
        margin: required clearance, m.
        spacing: bound on the curve length between samples, m (1 cm by default).
        checker: a CollisionChecker of ``world`` to reuse.
    """
    t, _ = verification_samples(traj, spacing)
    pts = traj.evaluate(t)
    return check_samples(world, pts, margin, spacing=spacing, checker=checker)
