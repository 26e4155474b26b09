"""The physical limit through a corridor: the time-optimal point-mass trajectory.

A point mass with piecewise-constant acceleration a_k, ``intervals`` equal steps per box
(step h_i = T_i / intervals in box i), from rest at the start to rest at the goal:

    minimise   sum_i T_i
    subject to p_{k+1} = p_k + h v_k + h^2 a_k / 2,  v_{k+1} = v_k + h a_k,
               |a_k + g e_z| <= thrust_accel,
               p_k, p_k + h v_k / 2, p_{k+1} in box i (the quadratic's Bernstein coefficients,
               so every point of the step lies in the box).

No attitude, rate or speed limit: a lower bound (up to the discretisation, which only
restricts the mass further) on the flight time of any vehicle with that thrust through the
corridor, to report trajectories against. ``ipopt_backend.solve_point_mass`` solves it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from quadlab.trajopt.corridor import box_overlaps
from quadlab.trajopt.errors import TrajoptError
from quadlab.trajopt.limits import GRAVITY
from quadlab.trajopt.trajectory import PiecewisePolynomial


@dataclass(frozen=True, eq=False)
class PointMassProblem:
    """A point-mass minimum-time problem (SI units), checked at construction.

    Attributes:
        boxes: (S, 6) corridor boxes, each overlapping the next.
        start, goal: (3,) rest positions in the first and last box.
        thrust_accel: m/s^2, the largest |a + g e_z|.
        intervals: constant-acceleration steps per box.
    """

    boxes: np.ndarray
    start: np.ndarray
    goal: np.ndarray
    thrust_accel: float
    intervals: int = 10

    def __post_init__(self) -> None:
        b = np.array(self.boxes, dtype=float)
        if b.ndim != 2 or b.shape[1] != 6 or len(b) == 0 or not np.all(np.isfinite(b)):
            raise TrajoptError(f"boxes: expected finite boxes of shape (S, 6), got {b.shape}")
        lo, hi = box_overlaps(b)
        gap = np.nonzero(np.any(hi <= lo, axis=1))[0]
        if len(gap):
            raise TrajoptError(f"boxes {gap[0]} and {gap[0] + 1} do not overlap: no corridor")
        for name, p, box in (("start", self.start, b[0]), ("goal", self.goal, b[-1])):
            p = np.asarray(p, dtype=float)
            if p.shape != (3,) or np.any(p < box[0::2]) or np.any(p > box[1::2]):
                raise TrajoptError(f"{name} {p.tolist()} is not a (3,) point inside its box")
        if not (np.isfinite(self.thrust_accel) and self.thrust_accel > GRAVITY):
            raise TrajoptError(
                f"thrust_accel must exceed gravity ({GRAVITY} m/s^2), got {self.thrust_accel}"
            )
        if not (isinstance(self.intervals, int) and self.intervals >= 1):
            raise TrajoptError(f"intervals must be an integer >= 1, got {self.intervals!r}")
        object.__setattr__(self, "boxes", b)
        object.__setattr__(self, "start", np.asarray(self.start, float))
        object.__setattr__(self, "goal", np.asarray(self.goal, float))


@dataclass(frozen=True, eq=False)
class PointMassSolution:
    """The time-optimal point-mass trajectory: ``trajectory`` (one quadratic piece per
    step), ``durations`` (S,) s per box, the IPOPT iterations and wall time (s)."""

    trajectory: PiecewisePolynomial
    durations: np.ndarray
    iterations: int
    solve_time: float

    @property
    def duration(self) -> float:
        """s, the limit."""
        return float(self.durations.sum())
