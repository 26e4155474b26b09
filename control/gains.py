"""Controller gains, designed the report's way.

The report (section II) picks a settling time T_s, sets the natural frequency
``w_n = 2 pi / T_s`` (as it writes it; the textbook 2 % settling-time rule would give
``w_n = 4 / (zeta T_s)``), matches ``e'' + Kd e' + Kp e = 0`` with
``e'' + 2 zeta w_n e' + w_n^2 e = 0`` and derates for hardware:
``Kp = 0.6 w_n^2`` and ``Kd = 0.7 (2 zeta w_n)`` with T_s = 1.627 s and zeta = 1.
The attitude gains are not given in the report ("tuned in simulation"); the defaults are
RotorPy's for its Crazyflie (kp_att 310, kd_att 57).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from quadlab.control.errors import ControlError


@dataclass(frozen=True)
class Gains:
    """Per-axis gains: kp (1/s^2), kd (1/s), kR (1/s^2), kw (1/s), each (3,)."""

    kp: np.ndarray
    kd: np.ndarray
    kR: np.ndarray
    kw: np.ndarray

    def __post_init__(self) -> None:
        for name in ("kp", "kd", "kR", "kw"):
            a = np.broadcast_to(np.asarray(getattr(self, name), dtype=float), (3,)).copy()
            if not np.all(np.isfinite(a)) or np.any(a < 0):
                raise ControlError(
                    f"gains.{name}: expected 3 finite numbers >= 0, got {a.tolist()}"
                )
            object.__setattr__(self, name, a)

    def vector(self) -> np.ndarray:
        """(12,) [kp, kd, kR, kw]."""
        return np.concatenate([self.kp, self.kd, self.kR, self.kw])


def report_gains(
    settling_time: float = 1.627,
    damping: float = 1.0,
    kp_derate: float = 0.6,
    kd_derate: float = 0.7,
    kR: float = 310.0,
    kw: float = 57.0,
) -> Gains:
    """Gains from the report's second-order design (see the module docstring)."""
    for name, v in (
        ("settling_time", settling_time),
        ("damping", damping),
        ("kp_derate", kp_derate),
        ("kd_derate", kd_derate),
    ):
        if not (np.isfinite(v) and v > 0):
            raise ControlError(f"{name} must be a positive number, got {v}")
    wn = 2.0 * np.pi / settling_time
    kp = kp_derate * wn**2
    kd = kd_derate * 2.0 * damping * wn
    return Gains(np.full(3, kp), np.full(3, kd), np.full(3, kR), np.full(3, kw))


def rotorpy_gains() -> Gains:
    """RotorPy SE3Control's default gains (position 6.5/6.5/15 and 4/4/9; attitude 310, 57)."""
    return Gains(
        np.array([6.5, 6.5, 15.0]), np.array([4.0, 4.0, 9.0]), np.full(3, 310.0), np.full(3, 57.0)
    )
