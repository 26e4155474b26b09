"""The time-optimal bound along a trajectory's geometric path under a thrust limit (toppra).

The path is the trajectory's own curve, re-parametrised by s in [0, 1]; the constraint is
||p''(t) + g e_z|| <= F. toppra handles polyhedral second-order constraints, so the ball is
replaced by the polytope of its tangent planes in 26 directions, which *contains* the ball:
the time found is therefore a lower bound on the true time-optimal flight along that path
(it can only be optimistic), and the ratio ``duration / bound`` an upper bound on how far
from optimal a trajectory is. toppra is imported when called (the ``bench`` or ``topp``
extra installs it).
"""

from __future__ import annotations

import itertools

import numpy as np
from quadlab.trajopt.errors import TrajoptError
from quadlab.trajopt.limits import GRAVITY
from quadlab.trajopt.trajectory import PiecewisePolynomial


def _directions() -> np.ndarray:
    d = np.array([v for v in itertools.product((-1, 0, 1), repeat=3) if any(v)], dtype=float)
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def time_optimal_bound(
    traj: PiecewisePolynomial, thrust_accel: float, samples: int = 400, gridpoints: int = 400
) -> float:
    """Least time (s) to fly ``traj``'s path from rest to rest with ||a + g e_z|| <= thrust_accel.

    Args:
        traj: the trajectory whose geometric path is used.
        thrust_accel: thrust limit per unit mass, m/s^2 (> g).
        samples: points of the path handed to toppra's spline.
        gridpoints: toppra's discretisation.
    """
    import toppra as ta
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    if not thrust_accel > GRAVITY:
        raise TrajoptError(f"thrust limit {thrust_accel} m/s^2 cannot hold the weight")
    ta.setup_logging("WARNING")
    t = np.linspace(0.0, traj.duration, samples)
    pts = traj.evaluate(t)
    keep = np.concatenate([[True], np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-9])
    ss = t[keep] / traj.duration
    path = ta.SplineInterpolator(ss, pts[keep])
    dirs = _directions()
    gvec = np.array([0.0, 0.0, GRAVITY])

    def inv_dyn(q, qd, qdd):
        return qdd + gvec

    con = constraint.SecondOrderConstraint(
        inv_dyn,
        lambda q: dirs,
        lambda q: np.full(len(dirs), thrust_accel),
        dof=3,
        discretization_scheme=constraint.DiscretizationType.Interpolation,
    )
    grid = np.linspace(0, 1, gridpoints)
    inst = algo.TOPPRA([con], path, gridpoints=grid, solver_wrapper="seidel")
    out = inst.compute_trajectory(0, 0)
    if out is None:
        raise TrajoptError("toppra found no time-optimal parametrisation of this path")
    return float(out.duration)
