"""Margin checks of trajectories by the collision layer's rule.

Samples are taken every dt with dt chosen so that the curve between two samples is at
most ``spacing`` long, using a rigorous speed bound: each segment is split into pieces, the
velocity on each piece is written in the Bernstein basis, and by the convex-hull property
every velocity component lies within its Bernstein coefficients. Each sample then needs
clearance >= margin + spacing / 2 (checked with fcl spheres), so no wall can slip between.
"""

from __future__ import annotations

import numpy as np
from quadlab.maps import CollisionChecker, MarginCheck, World, check_samples
from quadlab.trajopt.basis import control_point_matrix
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
    T = traj.durations[:, None, None]
    q = traj.coeffs[:, :, :3] * T ** np.arange(d + 1)[None, :, None]  # normalised time
    # Bernstein coefficients of the velocity on each sub-interval: (S, pieces, d, 3)
    bern = np.einsum("mn,snk->smk", control_point_matrix(d, 1, pieces), q) / T
    per_axis = np.abs(bern.reshape(traj.num_segments, pieces, d, 3)).max(axis=2)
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
