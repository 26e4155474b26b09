"""The names of the trajectory kinds and the default planners: what the pipeline builds
(``KINDS``) and what compare runs (``TRAJECTORIES``, ``PLANNERS``). Light on purpose: the
command line builds its options from them before it computes anything."""

from __future__ import annotations

KINDS = ("constant-velocity", "min-snap")
"""Trajectory kinds: the report's constant velocity on the dense path; minimum snap on the
shortcut waypoints (distance / speed times, or with ``optimize_time`` the collision-safe,
time-optimised and limit-scaled minimum snap of ``trajopt.safe``)."""

PLANNERS = ("astar", "dijkstra", "rrtconnect")
"""Default planners: the report's two grid searches and one OMPL planner (RRT-Connect, which
stops at its first solution and so is reproducible for a seed; BIT* is time-limited)."""
TRAJECTORIES = ("constant-velocity", "min-snap", "min-snap-flight-ready", "min-snap-optimized")
"""Trajectory kinds: the report's two, the flight-ready one (``experiments.flight_ready``,
certified across FLIGHT_READY_SETUPS' scenario set) and the uncertified optimised one."""
DEFAULT_TRAJECTORIES = TRAJECTORIES[:3]
"""What ``compare`` runs by default."""
