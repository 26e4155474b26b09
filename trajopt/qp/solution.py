"""The answer of a QP backend."""

from __future__ import annotations

from dataclasses import dataclass

from quadlab.trajopt.trajectory import PiecewisePolynomial


@dataclass(frozen=True, eq=False, init=False)
class QPSolution:
    """A solved minimum-derivative problem.

    Attributes:
        trajectory: the optimal PiecewisePolynomial (yaw zero).
        cost: sum over axes of the integral of the squared r-th derivative.
        backend: name of the backend that solved it.
        solve_time: wall time of the backend, s.
        status: the backend's status text ("solved" for the closed form).
    """

    trajectory: PiecewisePolynomial
    cost: float
    backend: str
    solve_time: float
    status: str = "solved"

    def __init__(
        self,
        trajectory: PiecewisePolynomial,
        cost: float,
        backend: str,
        solve_time: float,
        status: str = "solved",
    ) -> None:
        # frozen: one update of the instance dict, not five object.__setattr__ calls (the
        # generated __init__ costs a third of a ten-segment closed-form solve)
        vars(self).update(
            trajectory=trajectory, cost=cost, backend=backend, solve_time=solve_time, status=status
        )
