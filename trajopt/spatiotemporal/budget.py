"""The tracking budget: the clearance a trajectory keeps beyond the margin for the error its
controller will make.

A controller that follows its reference with a lag errs in position by about the lag's
share of the reference's change of acceleration: for a position loop of natural frequency
w_n whose acceleration lags by tau, the error is about (tau / w_n^2) |jerk|; a thrust or
mass error of a fraction d leaves about d |a + g e_z| / w_n^2 until the integrator removes
it. Gusts and motion-capture noise add a floor. So on piece i the trajectory keeps

    e_i = floor + extra_i + scale_i * (jerk_gain * J_i + accel_gain * A_i)

from every face of its corridor box (obstacles and room walls alike), where J_i and A_i bound
|jerk| and |acceleration| on piece i and the one before it (the error lags its cause). The
optimiser trades them: where the box leaves room it may be aggressive, where it does not it
spends time. Where a certificate finds the model short on a piece, the certify-and-tighten
loop (``experiments.flight_ready``) raises that piece's ``scale`` (the gains' weight there,
so the optimiser keeps further from the faces or slows it), or its ``extra`` where the
budget has no gain part. Calibrated gains per controller: ``control.budgets``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from quadlab.trajopt.errors import TrajoptError


@dataclass(frozen=True)
class TrackingBudget:
    """Predicted tracking error e = floor + extra + scale (jerk_gain |j| + accel_gain |a|),
    extra and scale per piece.

    Attributes:
        floor: m, the error with no manoeuvre (gusts, noise, steady offsets).
        jerk_gain: s^3, metres of error per m/s^3 of jerk (lag / w_n^2).
        accel_gain: s^2, metres of error per m/s^2 of acceleration (model error / w_n^2).
        extra: per-piece additions, m (empty: none); longer or shorter than the pieces is an
            error at solve time.
        scale: per-piece factors >= 1 of the gains (empty: all 1); same length rule.
    """

    floor: float = 0.0
    jerk_gain: float = 0.0
    accel_gain: float = 0.0
    extra: tuple[float, ...] = field(default=())
    scale: tuple[float, ...] = field(default=())

    def __post_init__(self) -> None:
        for f in ("floor", "jerk_gain", "accel_gain"):
            v = getattr(self, f)
            if not (isinstance(v, int | float) and np.isfinite(v) and v >= 0):
                raise TrajoptError(f"budget.{f} must be a number >= 0, got {v!r}")
        ex = tuple(float(x) for x in self.extra)
        if not all(np.isfinite(x) and x >= 0 for x in ex):
            raise TrajoptError(f"budget.extra must be numbers >= 0 m, got {self.extra}")
        object.__setattr__(self, "extra", ex)
        sc = tuple(float(x) for x in self.scale)
        if not all(np.isfinite(x) and x >= 1 for x in sc):
            raise TrajoptError(f"budget.scale must be numbers >= 1, got {self.scale}")
        object.__setattr__(self, "scale", sc)

    def extras(self, pieces: int) -> np.ndarray:
        """(pieces,) the per-piece additions, m."""
        return self._per_piece("extra", pieces, 0.0)

    def scales(self, pieces: int) -> np.ndarray:
        """(pieces,) the per-piece gain factors."""
        return self._per_piece("scale", pieces, 1.0)

    def scaled(self, factor: float) -> TrackingBudget:
        """The budget of a loop whose error is ``factor`` (>= 1) times this one's: floor,
        gains and extras times ``factor``, the per-piece scales kept."""
        if not (isinstance(factor, int | float) and np.isfinite(factor) and factor >= 1):
            raise TrajoptError(f"budget.scaled: expected a factor >= 1, got {factor!r}")
        return replace(
            self,
            floor=self.floor * factor,
            jerk_gain=self.jerk_gain * factor,
            accel_gain=self.accel_gain * factor,
            extra=tuple(x * factor for x in self.extra),
        )

    def _per_piece(self, name: str, pieces: int, default: float) -> np.ndarray:
        values = getattr(self, name)
        if not values:
            return np.full(pieces, default)
        if len(values) != pieces:
            raise TrajoptError(
                f"budget.{name} has {len(values)} values for a corridor of {pieces} boxes"
            )
        return np.array(values)
