"""``solve``: pick a backend for a MinDerivativeProblem."""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache
from importlib import import_module

from quadlab.trajopt.errors import TrajoptError
from quadlab.trajopt.qp.problem import MinDerivativeProblem
from quadlab.trajopt.qp.solution import QPSolution

BACKENDS = ("closed_form", "osqp", "cvxpy", "clarabel")
"""Backend names: closed_form (equality-only, O(M)), osqp (sparse QP, ADMM), cvxpy (the
readable reference), clarabel (sparse QP, interior point)."""


@lru_cache(maxsize=len(BACKENDS))
def _backend(name: str) -> Callable[[MinDerivativeProblem], QPSolution]:
    """The solve function of backend ``name``, imported on first use (osqp and cvxpy are
    heavy imports)."""
    if name not in BACKENDS:
        raise TrajoptError(f"unknown backend {name!r} (expected one of {BACKENDS})")
    module = import_module(
        f"quadlab.trajopt.qp.{name}" + ("" if name == "closed_form" else "_backend")
    )
    return getattr(module, f"solve_{name}")


def solve(problem: MinDerivativeProblem, backend: str | None = None) -> QPSolution:
    """Solve ``problem``. Default backend: closed_form without inequalities, else osqp."""
    if backend is None:
        c, free = problem.constraints, problem.free_waypoints
        has_ineq = (c is not None and len(c) > 0) or (free is not None and bool(free.any()))
        backend = "osqp" if has_ineq else "closed_form"
    elif not isinstance(backend, str):
        raise TrajoptError(f"backend: expected one of {BACKENDS}, got {backend!r}")
    return _backend(backend)(problem)
