"""The point-mass limit through a corridor: the bang-bang closed form, a lower bound on the
corridor optimiser's flights, every step inside its box, and named errors."""

from __future__ import annotations

import numpy as np
import pytest
from quadlab.maps import load_world
from quadlab.planners import plan
from quadlab.trajopt import TrajoptError
from quadlab.trajopt.corridor import grow_corridor
from quadlab.trajopt.limits import GRAVITY, DynamicLimits
from quadlab.trajopt.spatiotemporal import CorridorProblem, solve_corridor
from quadlab.trajopt.spatiotemporal.ipopt_backend import solve_point_mass
from quadlab.trajopt.spatiotemporal.point_mass import PointMassProblem
from quadlab.trajopt.verify import verify_trajectory


@pytest.mark.parametrize("d, f", [(3.0, 15.3), (1.2, 12.0), (5.0, 18.0)])
def test_a_straight_flight_is_bang_bang(d, f):
    # rest to rest over d metres in a level slab 0.2 mm high (no dipping to borrow thrust
    # from gravity) with the lateral acceleration a = sqrt(f^2 - g^2) the thrust ball
    # leaves: T = 2 sqrt(d / a); an even number of steps switches at the midpoint, so the
    # discretised optimum is the continuous one (1e-3 relative). In a tall box the mass is
    # faster: it dips and climbs, which the next assertion shows
    box = np.array([[-1.0, d + 1.0, -1.0, 1.0, 1.0 - 1e-4, 1.0 + 1e-4]])
    sol = solve_point_mass(PointMassProblem(box, [0.0, 0.0, 1.0], [d, 0.0, 1.0], f, intervals=4))
    a = np.sqrt(f**2 - GRAVITY**2)
    assert sol.duration == pytest.approx(2 * np.sqrt(d / a), rel=1e-3)
    np.testing.assert_allclose(sol.trajectory.evaluate(sol.duration), [d, 0.0, 1.0], atol=1e-6)
    tall = box.copy()
    tall[0, 4:] = 0.0, 2.0
    free = solve_point_mass(PointMassProblem(tall, [0.0, 0.0, 1.0], [d, 0.0, 1.0], f, 8))
    assert free.duration < sol.duration * 0.999


def test_the_limit_is_below_the_corridor_optimiser_and_keeps_the_margin():
    world = load_world("window_wall")
    limits = DynamicLimits(thrust_fraction=0.8, max_tilt=1.047, max_speed=6.0, max_body_rate=30.0)
    joins, boxes = grow_corridor(world, plan(world, margin=0.30, shortcut=True).path, 0.25)
    pm = solve_point_mass(
        PointMassProblem(boxes, world.start, world.goal, limits.thrust_accel), joins=joins
    )
    traj = solve_corridor(
        CorridorProblem(boxes, world.start, world.goal, limits), joins=joins
    ).trajectory
    # the corridor trajectory is a point-mass trajectory through the same boxes under the
    # same thrust, so it cannot be faster (1 % for the discretisation)
    assert pm.duration <= traj.duration * 1.01
    assert pm.duration >= 0.3 * traj.duration  # and not absurdly below it
    assert verify_trajectory(world, pm.trajectory, 0.25).min_clearance >= 0.25 - 1e-6


@pytest.mark.parametrize(
    "change, message",
    [
        ({"thrust_accel": 9.0}, "must exceed gravity"),
        ({"goal": [5.0, 0.5, 0.5]}, r"goal \[5\.0, 0\.5, 0\.5\] is not a \(3,\) point inside"),
        ({"boxes": np.array([[0, 1, 0, 1, 0, 1], [2, 3, 0, 1, 0, 1.0]])}, "do not overlap"),
        ({"intervals": 0}, "intervals must be an integer >= 1"),
    ],
)
def test_bad_problems_are_named(change, message):
    kw = {
        "boxes": np.array([[0, 1, 0, 1, 0, 1], [0.5, 2, 0, 1, 0, 1.0]]),
        "start": [0.5, 0.5, 0.5],
        "goal": [1.5, 0.5, 0.5],
        "thrust_accel": 15.0,
    }
    kw.update(change)
    with pytest.raises(TrajoptError, match=message):
        PointMassProblem(**kw)
