"""The vehicle state as a typed dataclass, and its packed array form."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from quadlab.control.errors import ControlError


@dataclass(frozen=True)
class State:
    """Quadrotor state (SI units).

    Attributes:
        x: (3,) position, m. v: (3,) velocity, m/s.
        q: (4,) unit quaternion [i, j, k, w] (scalar last, as RotorPy and scipy), body to world.
        w: (3,) body angular velocity, rad/s.
        rotor_speeds: (4,) rad/s.
    """

    x: np.ndarray
    v: np.ndarray
    q: np.ndarray
    w: np.ndarray
    rotor_speeds: np.ndarray

    def pack(self) -> np.ndarray:
        """(17,) array [x, v, q, w, rotor_speeds]."""
        return np.concatenate([self.x, self.v, self.q, self.w, self.rotor_speeds]).astype(float)

    @classmethod
    def unpack(cls, s: np.ndarray) -> State:
        """From a (17,) array."""
        s = np.asarray(s, dtype=float)
        if s.shape != (17,):
            raise ControlError(f"state vector: expected shape (17,), got {s.shape}")
        return cls(s[0:3].copy(), s[3:6].copy(), s[6:10].copy(), s[10:13].copy(), s[13:17].copy())

    @classmethod
    def hover(cls, position: np.ndarray, rotor_speed: float, yaw: float = 0.0) -> State:
        """At rest at ``position`` (m) with heading ``yaw`` (rad) and rotors at ``rotor_speed``."""
        p = np.asarray(position, dtype=float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ControlError(f"hover position: expected 3 finite numbers, got {position!r}")
        q = np.array([0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)])
        return cls(p, np.zeros(3), q, np.zeros(3), np.full(4, float(rotor_speed)))

    def check(self) -> None:
        """Raise ControlError naming the field when a value is non-finite or q is not unit."""
        for name in ("x", "v", "q", "w", "rotor_speeds"):
            a = np.asarray(getattr(self, name), dtype=float)
            size = 4 if name in ("q", "rotor_speeds") else 3
            if a.shape != (size,):
                raise ControlError(f"state.{name}: expected shape ({size},), got {a.shape}")
            if not np.all(np.isfinite(a)):
                raise ControlError(f"state.{name}: non-finite value {a.tolist()}")
        if abs(np.linalg.norm(self.q) - 1.0) > 1e-6:
            raise ControlError(
                f"state.q: not a unit quaternion (norm {np.linalg.norm(self.q):.6f})"
            )
