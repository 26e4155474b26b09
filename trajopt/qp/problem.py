"""The minimum-derivative problem.

Minimise ``sum over axes of integral (d^r p / dt^r)^2 dt`` over piecewise polynomials of
degree 2r - 1 through the waypoints at the given segment times, with the derivatives of
orders 1..r-1 fixed at both ends (rest by default) and continuous at interior waypoints,
plus optional linear inequalities on values of the trajectory at chosen times. The
optimum is C^(2r-2). r = 1 is the piecewise-linear (constant-velocity) trajectory, r = 4
minimum snap (degree 7), r = 2 and 3 minimum acceleration and jerk.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from math import isfinite
from types import ModuleType

import numpy as np
from quadlab.trajopt.errors import TrajoptError


def _shape_ok(got: tuple[int, ...], want: tuple[int | None, ...]) -> bool:
    if len(got) != len(want):
        return False
    for w, g in zip(want, got, strict=True):
        if w is not None and w != g:
            return False
    return True


def _array(name: str, value: object, shape: tuple[int | None, ...]) -> np.ndarray:
    """A read-only float64 copy of value with the given shape (None: any) and finite values."""
    a = np.array(value, dtype=float)
    if not _shape_ok(a.shape, shape):
        want = str(tuple("N" if s is None else s for s in shape)).replace("'", "")
        raise TrajoptError(f"{name}: expected shape {want}, got {a.shape}")
    # a finite sum is the fast test; an infinite one may be overflow, so look closer
    if not isfinite(np.add.reduce(a, axis=None)) and not np.isfinite(a).all():
        raise TrajoptError(f"{name}: values must be finite")
    a.flags.writeable = False
    return a


@lru_cache(maxsize=1)
def _scan() -> ModuleType:
    """The compiled input scan (imported on first use: numba is a heavy import)."""
    from quadlab.trajopt.qp import _problem_kernel

    return _problem_kernel


@lru_cache(maxsize=8)
def _rest(r: int) -> np.ndarray:
    """(r - 1, 3) read-only zeros: derivatives of a state at rest."""
    z = np.zeros((r - 1, 3))
    z.flags.writeable = False
    return z


@dataclass(frozen=True, eq=False)
class LinearConstraints:
    """Rows ``lower <= direction . p^(order)(breaks[segment] + tau) <= upper``.

    Attributes (K rows):
        segment: (K,) int segment indices.
        tau: (K,) times since the segment's start, s (0 <= tau <= duration of the segment).
        order: (K,) int derivative orders (0 position, 1 velocity, ...).
        direction: (K, 3) row vectors over x, y, z.
        lower, upper: (K,) bounds (-inf / inf allowed), units of the derivative.
    """

    segment: np.ndarray
    tau: np.ndarray
    order: np.ndarray
    direction: np.ndarray
    lower: np.ndarray
    upper: np.ndarray

    def __post_init__(self) -> None:
        seg = np.asarray(self.segment)
        k = len(seg)
        if seg.ndim != 1 or not np.issubdtype(seg.dtype, np.integer):
            raise TrajoptError(f"segment: expected (K,) integers, got {seg.dtype} {seg.shape}")
        for name, shape in (("tau", (k,)), ("direction", (k, 3))):
            object.__setattr__(self, name, _array(name, getattr(self, name), shape))
        order = np.asarray(self.order)
        if order.shape != (k,) or not np.issubdtype(order.dtype, np.integer) or np.any(order < 0):
            raise TrajoptError(f"order: expected ({k},) integers >= 0, got {order}")
        for name in ("lower", "upper"):
            a = np.array(getattr(self, name), dtype=float)
            if a.shape != (k,) or np.any(np.isnan(a)):
                raise TrajoptError(
                    f"{name}: expected ({k},) numbers (inf allowed), got shape {a.shape}"
                )
            object.__setattr__(self, name, a)
        if np.any(self.lower > self.upper):
            raise TrajoptError("lower must not exceed upper")
        object.__setattr__(self, "segment", seg.astype(np.int64))
        object.__setattr__(self, "order", order.astype(np.int64))

    def __len__(self) -> int:
        return len(self.segment)

    @staticmethod
    def concatenate(parts: list[LinearConstraints]) -> LinearConstraints:
        """One set of rows from several."""
        return LinearConstraints(
            *(
                np.concatenate([getattr(p, f) for p in parts])
                for f in ("segment", "tau", "order", "direction", "lower", "upper")
            )
        )


@dataclass(frozen=True, eq=False, init=False)
class MinDerivativeProblem:
    """A minimum-derivative trajectory problem (see the module docstring), checked at
    construction.

    Attributes:
        waypoints: (M + 1, 3) positions, m.
        durations: (M,) segment times, s (> 0).
        order: r >= 1, the derivative whose squared integral is minimised.
        start_derivatives: (r - 1, 3) derivatives of orders 1..r-1 at the start (zeros: rest).
        end_derivatives: (r - 1, 3) the same at the end.
        constraints: optional LinearConstraints.
        free_waypoints: optional (M + 1,) bool mask of interior waypoints whose position is
            not fixed (only continuous; constrain it with ``constraints``, e.g. a corridor);
            the given position is then only a guess. The ends are always fixed.

    The arrays are read-only float64 copies of the arguments.
    """

    waypoints: np.ndarray
    durations: np.ndarray
    order: int = 4
    start_derivatives: np.ndarray | None = None
    end_derivatives: np.ndarray | None = None
    constraints: LinearConstraints | None = None
    free_waypoints: np.ndarray | None = None

    def __init__(
        self,
        waypoints: object,
        durations: object,
        order: int = 4,
        start_derivatives: object | None = None,
        end_derivatives: object | None = None,
        constraints: LinearConstraints | None = None,
        free_waypoints: object | None = None,
    ) -> None:
        # written out rather than generated: at ten segments the generated frozen __init__
        # and three numpy reductions cost several closed-form solves (bench_minsnap)
        r = order
        if isinstance(r, bool) or not isinstance(r, (int, np.integer)) or not 1 <= r <= 6:
            raise TrajoptError(f"order: expected an integer 1..6, got {r!r}")
        r = int(r)
        w = np.array(waypoints, dtype=float)
        if w.ndim != 2 or w.shape[1] != 3:
            raise TrajoptError(f"waypoints: expected shape (N, 3), got {w.shape}")
        if len(w) < 2:
            raise TrajoptError(f"waypoints: expected at least 2 points, got {len(w)}")
        t = np.array(durations, dtype=float)
        if t.shape != (len(w) - 1,):
            raise TrajoptError(f"durations: expected shape ({len(w) - 1},), got {t.shape}")
        k = _scan()
        kind, i = k.first_fault(w, t)
        if kind == k.WAYPOINT_NOT_FINITE:
            raise TrajoptError(f"waypoints: values must be finite (row {i})")
        if kind == k.DURATION_NOT_FINITE:
            raise TrajoptError(f"durations: values must be finite (durations[{i}] = {t[i]})")
        if kind == k.DURATION_NOT_POSITIVE:
            raise TrajoptError(f"durations[{i}] = {t[i]}: every segment time must be > 0 s")
        w.setflags(write=False)
        t.setflags(write=False)
        if start_derivatives is None:
            start = _rest(r)
        else:
            start = _array("start_derivatives", start_derivatives, (r - 1, 3))
        if end_derivatives is None:
            end = _rest(r)
        else:
            end = _array("end_derivatives", end_derivatives, (r - 1, 3))
        f = free_waypoints
        if f is not None:
            f = np.asarray(f)
            if f.shape != (len(w),) or f.dtype != bool:
                raise TrajoptError(
                    f"free_waypoints: expected a ({len(w)},) bool mask, got {f.dtype} {f.shape}"
                )
            if f[0] or f[-1]:
                raise TrajoptError("free_waypoints: the first and last waypoints must stay fixed")
            f = f.copy()
        c = constraints
        if c is not None:
            if not isinstance(c, LinearConstraints):
                raise TrajoptError("constraints: expected LinearConstraints")
            m = len(t)
            if np.any((c.segment < 0) | (c.segment >= m)):
                raise TrajoptError(f"constraints.segment: indices must be in 0..{m - 1}")
            if np.any((c.tau < -1e-12) | (c.tau > t[c.segment] + 1e-12)):
                raise TrajoptError("constraints.tau: times must lie within their segment")
            if np.any(c.order > 2 * r - 1):
                raise TrajoptError(f"constraints.order: at most {2 * r - 1} for degree {2 * r - 1}")
        # frozen: one update of the instance dict in place of seven object.__setattr__ calls
        vars(self).update(
            waypoints=w,
            durations=t,
            order=r,
            start_derivatives=start,
            end_derivatives=end,
            constraints=c,
            free_waypoints=f,
        )

    @property
    def degree(self) -> int:
        """Polynomial degree 2r - 1."""
        return 2 * self.order - 1

    @property
    def num_segments(self) -> int:
        """M."""
        return len(self.durations)
