"""The corridor problem: minimum time plus smoothness through a safe flight corridor.

Over degree-7 pieces p_i (one per box; the minimum-snap pieces through the joins, C^6 at
them, at rest at both ends: ``minco``), with free joins and free durations T_i:

    minimise   sum_i T_i + weight * sum_i integral_0^T_i |d^4 p_i / dt^4|^2 dt
    subject to p_i(t) in box_i shrunk by e_i (the tracking budget, ``budget``; not at the
               start, where the vehicle waits at rest),
               |v| <= max_speed, |a + g e_z| <= thrust_accel, tilt <= max_tilt,
               a_z + g >= vertical_floor, |j| <= max_body_rate * vertical_floor,

each imposed on the Bernstein coefficients of the piece's derivative, so it holds for every
t by the convex-hull property (the sets are convex).
The body-rate bound follows: the rate is at most |j| / |a + g e_z| <= |j| / (a_z + g).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from quadlab.trajopt.corridor import box_overlaps
from quadlab.trajopt.errors import TrajoptError
from quadlab.trajopt.limits import GRAVITY, DynamicLimits
from quadlab.trajopt.spatiotemporal.budget import TrackingBudget


@dataclass(frozen=True, eq=False)
class CorridorProblem:
    """A corridor problem (SI units), checked at construction.

    Attributes:
        boxes: (S, 6) boxes [xmin, xmax, ymin, ymax, zmin, zmax], one per piece, each
            overlapping the next (``trajopt.corridor.build_corridor``: every box keeps the
            margin from every obstacle and lies inside the room).
        start, goal: (3,) rest positions inside the first and last box.
        limits: DynamicLimits.
        budget: TrackingBudget kept from every box face.
        weight: smoothness weight, s per unit of the snap integral (m^2/s^7). On the lab's
            maps 1e-5 gave trajectories 10-25 % longer than 1e-6, and 1e-7 ones up to 6 %
            shorter: the tracking budget, not the snap, keeps a fast trajectory trackable.
        min_duration, max_duration: bounds of each T_i, s.
        min_durations: (S,) per-piece lower bounds on T_i, s (each at least
            ``min_duration``; empty: ``min_duration`` for every piece), e.g. a slower
            arrival (the pieces before the end: ``experiments.flight_ready``'s arrival rule).
    """

    boxes: np.ndarray
    start: np.ndarray
    goal: np.ndarray
    limits: DynamicLimits = field(default_factory=DynamicLimits)
    budget: TrackingBudget = field(default_factory=TrackingBudget)
    weight: float = 1e-6
    min_duration: float = 0.02
    max_duration: float = 20.0
    min_durations: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        b = np.array(self.boxes, dtype=float)
        if b.ndim != 2 or b.shape[1] != 6 or len(b) == 0:
            raise TrajoptError(f"boxes: expected shape (S, 6) with S >= 1, got {b.shape}")
        if not np.all(np.isfinite(b)) or np.any(b[:, 1::2] <= b[:, 0::2]):
            raise TrajoptError("boxes: expected finite boxes with min < max on every axis")
        s = np.array(self.start, dtype=float)
        g = np.array(self.goal, dtype=float)
        for name, p in (("start", s), ("goal", g)):
            if p.shape != (3,) or not np.all(np.isfinite(p)):
                raise TrajoptError(f"{name}: expected a finite (3,) position, got {p}")
        if not (np.isfinite(self.weight) and self.weight >= 0):
            raise TrajoptError(f"weight must be >= 0, got {self.weight}")
        if not 0 < self.min_duration < self.max_duration:
            raise TrajoptError("durations: expected 0 < min_duration < max_duration")
        if self.min_durations:
            m = np.asarray(self.min_durations, dtype=float)
            if m.shape != (len(b),) or not np.all(np.isfinite(m)) or np.any(m >= self.max_duration):
                raise TrajoptError(
                    f"min_durations: expected {len(b)} finite values below max_duration "
                    f"({self.max_duration:g} s), got {np.round(m, 4).tolist()}"
                )
        lo, hi = box_overlaps(b)
        gap = np.where(np.any(hi - lo <= 0, axis=1))[0]
        if len(gap):
            raise TrajoptError(f"boxes {gap[0]} and {gap[0] + 1} do not overlap: no corridor")
        extra = self.budget.extras(len(b))
        self.budget.scales(len(b))  # the right length
        need = self.budget.floor + extra
        half = 0.5 * np.min(b[:, 1::2] - b[:, 0::2], axis=1)
        thin = np.where(need >= half)[0]
        if len(thin):
            i = int(thin[0])
            raise TrajoptError(
                f"box {i} ({np.round(b[i], 3).tolist()}) is {2 * half[i]:.3f} m thin: it cannot keep the "
                f"tracking budget's {need[i]:.3f} m from both faces"
            )
        for name, p, i in (("start", s, 0), ("goal", g, len(b) - 1)):
            room = min(np.min(p - b[i, 0::2]), np.min(b[i, 1::2] - p))
            if room < (need[i] if name == "goal" else 0.0):
                raise TrajoptError(
                    f"the {name} {np.round(p, 3).tolist()} is {room:.3f} m from its corridor box's face, "
                    f"less than the tracking budget's {need[i]:.3f} m there"
                )
        if self.vertical_floor >= self.limits.thrust_accel:
            raise TrajoptError("limits: the thrust leaves no room above the vertical floor")
        for name, v in (("boxes", b), ("start", s), ("goal", g)):
            v.flags.writeable = False
            object.__setattr__(self, name, v)

    @property
    def pieces(self) -> int:
        """Number of pieces S (one per box)."""
        return len(self.boxes)

    @property
    def duration_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """((S,), (S,)) lower and upper bounds of the durations T_i, s."""
        S = len(self.boxes)
        lo = np.full(S, self.min_duration)
        if self.min_durations:
            lo = np.maximum(lo, np.asarray(self.min_durations, dtype=float))
        return lo, np.full(S, self.max_duration)

    @property
    def overlaps(self) -> tuple[np.ndarray, np.ndarray]:
        """((S - 1, 3), (S - 1, 3)) lower and upper corners of consecutive boxes' overlaps, m."""
        return box_overlaps(self.boxes)

    @property
    def vertical_floor(self) -> float:
        """Least vertical thrust per unit mass, m/s^2: the limits' least thrust or half the
        weight, whichever is more (no free-fall dives; it also bounds the body rate)."""
        return max(self.limits.min_thrust_fraction * self.limits.max_thrust_accel, 0.5 * GRAVITY)
